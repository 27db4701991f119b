# aldmpd, the real-time executive over LCM (docs/daemon.md): a thin program over
# aldmp_executive (executive/).
add_executable(aldmpd aldmpd.cpp)
target_link_libraries(aldmpd PRIVATE aldmp_executive)
aldmp_target_warnings(aldmpd)
set_property(TARGET aldmpd PROPERTY
  INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}" ${ALDMP_PROGRAM_INSTALL_RPATH})
install(TARGETS aldmpd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# Tick compute time of a 7-DOF, N = 50 primitive (docs/daemon.md, "Measured").
add_executable(aldmpd_bench_tick bench_tick.cpp)
target_link_libraries(aldmpd_bench_tick PRIVATE aldmp_executive)
target_compile_definitions(aldmpd_bench_tick PRIVATE
  ALDMP_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
aldmp_target_warnings(aldmpd_bench_tick)

# A simulated robot (tests and the demo): follows the setpoints with a lag, publishes
# lcmt_robot_state, scripted holds, pushes and silence.
add_executable(aldmp_sim_robot sim_robot.cpp)
# aldmp/wire_names.hpp (the channel names) and read_csv for --guide.
target_link_libraries(aldmp_sim_robot PRIVATE aldmp::aldmp aldmp_lcmtypes lcm)
aldmp_target_warnings(aldmp_sim_robot)
set_target_properties(aldmp_sim_robot PROPERTIES INSTALL_RPATH_USE_LINK_PATH ON
  INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
install(TARGETS aldmp_sim_robot RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# The service: the unit (written at install time with that install's paths), the example
# configuration in <sysconfdir>/aldmp/, and the sysusers.d entry of its user.
install(FILES ${PROJECT_SOURCE_DIR}/config/aldmpd.yaml DESTINATION ${CMAKE_INSTALL_SYSCONFDIR}/aldmp)
install(CODE "
  set(ALDMP_UNIT_TEMPLATE \"${PROJECT_SOURCE_DIR}/config/aldmpd.service.in\")
  set(ALDMP_SYSUSERS \"${PROJECT_SOURCE_DIR}/config/aldmpd.sysusers\")
  set(ALDMP_BINDIR \"${CMAKE_INSTALL_BINDIR}\")
  set(ALDMP_SYSCONFDIR \"${CMAKE_INSTALL_SYSCONFDIR}\")
  include(\"${PROJECT_SOURCE_DIR}/cmake/AldmpInstallUnit.cmake\")")
