# aldmp: the shell tool (docs/cli.md). Offline subcommands here; `send` and `echo` (the LCM
# client, issue 4) come from lcm_client.cpp when ALDMP_BUILD_LCM is ON and that file exists.
add_executable(aldmp_cli
  main.cpp
  cli_args.cpp
  cli_common.cpp
  fit_command.cpp
  features_command.cpp
  rollout_command.cpp
  inspect_command.cpp
  plot_command.cpp
  generalize_command.cpp
  pose_commands.cpp
)
set_target_properties(aldmp_cli PROPERTIES OUTPUT_NAME aldmp)
target_link_libraries(aldmp_cli PRIVATE aldmp::aldmp Threads::Threads)
target_compile_definitions(aldmp_cli PRIVATE
  ALDMP_VERSION="${PROJECT_VERSION}"
  # `aldmp plot` runs the drawing script with the project venv's Python (env ALDMP_PYTHON wins).
  ALDMP_DEFAULT_PYTHON="${PROJECT_SOURCE_DIR}/.venv/bin/python"
  ALDMP_SOURCE_PLOT_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/aldmp_plot.py"
  ALDMP_INSTALLED_PLOT_SCRIPT="${CMAKE_INSTALL_DATADIR}/aldmp/aldmp_plot.py")
aldmp_target_warnings(aldmp_cli)

if(ALDMP_BUILD_LCM AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/lcm_client.cpp)
  target_sources(aldmp_cli PRIVATE lcm_client.cpp teach.cpp record_command.cpp
    compare_command.cpp)
  target_link_libraries(aldmp_cli PRIVATE aldmp_lcmtypes lcm aldmp_executive)  # lcm_url.hpp
  target_compile_definitions(aldmp_cli PRIVATE ALDMP_HAVE_LCM_CLIENT=1)
endif()

# The installed binary finds LCM through its install RPATH (lib/aldmp, see the top CMakeLists).
set_property(TARGET aldmp_cli PROPERTY
  INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}" ${ALDMP_PROGRAM_INSTALL_RPATH})
install(TARGETS aldmp_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES aldmp_plot.py DESTINATION ${CMAKE_INSTALL_DATADIR}/aldmp)

# aldmp_sim_arm (docs/sim_arm.md): a Python program with its modules and the generated Drake LCM
# types beside it, run with a Python that has pybullet, lcm and numpy (the project venv's).
if(ALDMP_BUILD_LCM)
  set(_aldmp_sim_arm_dir ${CMAKE_INSTALL_DATADIR}/aldmp/sim_arm)
  install(PROGRAMS sim_arm/aldmp_sim_arm.py DESTINATION ${_aldmp_sim_arm_dir})
  install(PROGRAMS sim_arm/move_arm.py DESTINATION ${_aldmp_sim_arm_dir})
  install(FILES sim_arm/arm.py sim_arm/drivers.py DESTINATION ${_aldmp_sim_arm_dir})
  install(DIRECTORY ${ALDMP_LCM_PYTHON_PATH}/drake DESTINATION ${_aldmp_sim_arm_dir}
          FILES_MATCHING PATTERN "*.py")
endif()
