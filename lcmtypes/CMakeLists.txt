# The wire contract of aldmpd: LCM types of package `aldmp`, generated at build time for C++
# (aldmp_lcmtypes, header-only: #include "aldmp/lcmt_setpoint.hpp"), Java (a jar for lcm-spy:
# aldmp_lcmtypes.jar) and Python (package `aldmp` under this build folder, for scripts).
# Beside them, package `drake`: the four robot driver types of Drake (drake-iiwa-driver,
# drake-franka-driver, Drake's hardware_sim), copied verbatim from RobotLocomotion/drake's
# lcmtypes/ (BSD 3-Clause, the notice at the top of each file) so that their fingerprints are
# Drake's (tests/daemon/test_drake_wire.cpp pins them); generated into the same three
# (#include "drake/lcmt_iiwa_status.hpp", drake.lcmt_iiwa_status, `from drake import ...`).
set(ALDMP_LCM_TYPES
  ${CMAKE_CURRENT_SOURCE_DIR}/lcmt_target_command.lcm
  ${CMAKE_CURRENT_SOURCE_DIR}/lcmt_phase_command.lcm
  ${CMAKE_CURRENT_SOURCE_DIR}/lcmt_setpoint.lcm
  ${CMAKE_CURRENT_SOURCE_DIR}/lcmt_ack.lcm
  ${CMAKE_CURRENT_SOURCE_DIR}/lcmt_status.lcm
  ${CMAKE_CURRENT_SOURCE_DIR}/lcmt_robot_state.lcm
  ${CMAKE_CURRENT_SOURCE_DIR}/lcmt_pose_setpoint.lcm
  ${CMAKE_CURRENT_SOURCE_DIR}/lcmt_pose_target.lcm
  ${CMAKE_CURRENT_SOURCE_DIR}/drake/lcmt_iiwa_command.lcm
  ${CMAKE_CURRENT_SOURCE_DIR}/drake/lcmt_iiwa_status.lcm
  ${CMAKE_CURRENT_SOURCE_DIR}/drake/lcmt_panda_command.lcm
  ${CMAKE_CURRENT_SOURCE_DIR}/drake/lcmt_panda_status.lcm
)

lcm_wrap_types(
  CPP_HEADERS aldmp_lcm_cpp_headers
  JAVA_SOURCES aldmp_lcm_java_sources
  PYTHON_SOURCES aldmp_lcm_python_sources
  ${ALDMP_LCM_TYPES}
)

lcm_add_library(aldmp_lcmtypes CPP ${aldmp_lcm_cpp_headers})
# SYSTEM: the generated code is not ours to keep warning-free (-Wconversion in size casts).
target_include_directories(aldmp_lcmtypes SYSTEM INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}>)
target_link_libraries(aldmp_lcmtypes INTERFACE lcm)

# Python bindings: PYTHONPATH=<build>/lcmtypes, then `from aldmp import lcmt_setpoint` (and
# `from drake import lcmt_iiwa_status`).
add_custom_target(aldmp_lcmtypes_python ALL DEPENDS ${aldmp_lcm_python_sources})
set(ALDMP_LCM_PYTHON_PATH ${CMAKE_CURRENT_BINARY_DIR} CACHE INTERNAL
    "PYTHONPATH that holds the generated aldmp LCM types")

# Java bindings in a jar, for lcm-spy (CLASSPATH=<build>/lcmtypes/aldmp_lcmtypes.jar lcm-spy)
# and for the headless decoding test.
find_package(Java 11 REQUIRED COMPONENTS Development)
include(UseJava)
get_target_property(ALDMP_LCM_JAR lcm-java JAR_FILE)
set(ALDMP_LCM_JAR ${ALDMP_LCM_JAR} CACHE INTERNAL "lcm.jar of the LCM wheel")
add_jar(aldmp_lcmtypes_jar
  SOURCES ${aldmp_lcm_java_sources}
  INCLUDE_JARS ${ALDMP_LCM_JAR}
  OUTPUT_NAME aldmp_lcmtypes)
get_target_property(ALDMP_LCMTYPES_JAR aldmp_lcmtypes_jar JAR_FILE)
set(ALDMP_LCMTYPES_JAR ${ALDMP_LCMTYPES_JAR} CACHE INTERNAL "jar of the aldmp LCM types")
