# The Python package `aldmp` (docs/python.md): the extension module aldmp._core over the same
# aldmp::aldmp library as the daemon and the CLI, the pure-Python parts in python/aldmp/, the
# LCM types of lcmtypes/ generated for Python by the lcm wheel's lcm-gen (the aldmpd client
# uses them with the `lcm` package), and type stubs of the module made by nanobind's stubgen.
# Built by pyproject.toml (scikit-build-core) with ALDMP_BUILD_PYTHON=ON; everything installs
# into the wheel's aldmp/ folder (component python).
find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
execute_process(COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
                OUTPUT_VARIABLE nanobind_ROOT OUTPUT_STRIP_TRAILING_WHITESPACE
                COMMAND_ERROR_IS_FATAL ANY)
find_package(nanobind CONFIG REQUIRED)

nanobind_add_module(aldmp_python NB_STATIC
  src/main.cpp
  src/module.cpp
  src/execution.cpp
  src/library.cpp
  src/pose.cpp
  src/wire.cpp)
set_target_properties(aldmp_python PROPERTIES OUTPUT_NAME _core)
target_link_libraries(aldmp_python PRIVATE aldmp::aldmp)
target_compile_definitions(aldmp_python PRIVATE ALDMP_VERSION="${PROJECT_VERSION}")
# Our warning set on our sources; nanobind's headers are not ours to keep warning-free.
set_target_properties(nanobind-static PROPERTIES SYSTEM ON)
aldmp_target_warnings(aldmp_python)
install(TARGETS aldmp_python LIBRARY DESTINATION aldmp COMPONENT python)

nanobind_add_stub(aldmp_python_stub
  MODULE aldmp._core
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/stub/_core.pyi
  PYTHON_PATH ${CMAKE_CURRENT_BINARY_DIR}/stub_path
  DEPENDS aldmp_python)
# stubgen imports aldmp._core: a package folder in the build tree holding only the module.
add_custom_command(TARGET aldmp_python POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/stub_path/aldmp
  COMMAND ${CMAKE_COMMAND} -E touch ${CMAKE_CURRENT_BINARY_DIR}/stub_path/aldmp/__init__.py
  COMMAND ${CMAKE_COMMAND} -E copy $<TARGET_FILE:aldmp_python> ${CMAKE_CURRENT_BINARY_DIR}/stub_path/aldmp/)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/stub/_core.pyi DESTINATION aldmp COMPONENT python)

# The LCM types, by lcm-gen of the lcm wheel that the build's Python has (a build requirement).
execute_process(COMMAND "${Python_EXECUTABLE}" -c
                "import lcm, os; print(os.path.dirname(os.path.dirname(lcm.__file__)))"
                OUTPUT_VARIABLE _aldmp_lcm_prefix OUTPUT_STRIP_TRAILING_WHITESPACE
                RESULT_VARIABLE _aldmp_lcm_found)
find_program(ALDMP_LCM_GEN lcm-gen HINTS "${_aldmp_lcm_prefix}/bin" NO_DEFAULT_PATH)
if(NOT ALDMP_LCM_GEN)
  message(FATAL_ERROR "lcm-gen not found: ${Python_EXECUTABLE} needs the lcm wheel (pip install lcm==1.5.3)")
endif()
set(_aldmp_lcm_names lcmt_target_command lcmt_phase_command lcmt_setpoint lcmt_ack lcmt_status
    lcmt_robot_state lcmt_pose_setpoint lcmt_pose_target)
set(_aldmp_lcm_sources)
set(_aldmp_lcm_outputs)
foreach(name IN LISTS _aldmp_lcm_names)
  list(APPEND _aldmp_lcm_sources ${PROJECT_SOURCE_DIR}/lcmtypes/${name}.lcm)
  list(APPEND _aldmp_lcm_outputs ${CMAKE_CURRENT_BINARY_DIR}/lcmgen/aldmp/${name}.py)
endforeach()
add_custom_command(OUTPUT ${_aldmp_lcm_outputs}
  COMMAND ${ALDMP_LCM_GEN} --python --ppath ${CMAKE_CURRENT_BINARY_DIR}/lcmgen ${_aldmp_lcm_sources}
  DEPENDS ${_aldmp_lcm_sources}
  COMMENT "lcm-gen --python: the aldmp LCM types")
add_custom_target(aldmp_python_lcmtypes ALL DEPENDS ${_aldmp_lcm_outputs})
# Not lcm-gen's aldmp/__init__.py: the package's own imports the types where it needs them.
install(FILES ${_aldmp_lcm_outputs} DESTINATION aldmp COMPONENT python)
