# Tests of aldmpd: the tick driven deterministically, the LCM side in process over memq://,
# and the real daemon binary with clients over udpm inside a private network namespace that
# the test binary makes for itself (main.cpp), plus lcm-spy's decoding of its traffic.
add_executable(aldmp_daemon_tests
  main.cpp
  daemon_test_util.cpp
  test_spsc_queue.cpp
  test_executive.cpp
  test_executive_properties.cpp
  test_config.cpp
  test_node_memq.cpp
  test_generalized_start.cpp
  test_allocation.cpp
  test_daemon_process.cpp
  test_daemon_safety.cpp
  test_hostile.cpp
  test_robot_loop.cpp
  test_safety.cpp
  test_supervisor.cpp
  test_safety_pose.cpp
  safety_checks.cpp
  test_robot_process.cpp
  test_pose_process.cpp
  test_pose_cli.cpp
  test_pose_executive.cpp
  test_lcm_url.cpp
  test_daemon_random.cpp
  test_wire_names.cpp
  test_drake_wire.cpp
  test_driver_mode.cpp
  test_auth.cpp
  test_auth_process.cpp
)
target_link_libraries(aldmp_daemon_tests PRIVATE
  aldmp_executive aldmp_allocation_counter GTest::gtest)

# The headless stand-in for lcm-spy: decodes a log through lcm.spy.LCMTypeDatabase.
include(UseJava)  # per directory: it sets the classpath separator of add_jar
add_jar(aldmp_decode_log java/DecodeLog.java
  INCLUDE_JARS ${ALDMP_LCM_JAR} aldmp_lcmtypes_jar
  OUTPUT_NAME aldmp_decode_log)
get_target_property(_aldmp_decode_jar aldmp_decode_log JAR_FILE)
get_filename_component(_aldmp_lcm_prefix "${lcm_DIR}/../../.." ABSOLUTE)
# The hostile sender of the flood test and of daemon/scripts/flood.sh.
add_executable(aldmp_flood flood_sender.cpp daemon_test_util.cpp)
target_link_libraries(aldmp_flood PRIVATE aldmp_executive)
target_compile_definitions(aldmp_flood PRIVATE ALDMP_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
  ALDMP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
aldmp_target_warnings(aldmp_flood)
add_dependencies(aldmp_daemon_tests aldmpd aldmp_cli aldmp_decode_log aldmp_flood aldmp_sim_robot)

target_compile_definitions(aldmp_daemon_tests PRIVATE
  ALDMP_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
  ALDMP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  ALDMPD="$<TARGET_FILE:aldmpd>"
  ALDMP_CLI="$<TARGET_FILE:aldmp_cli>"
  ALDMP_FLOOD="$<TARGET_FILE:aldmp_flood>"
  ALDMP_SIM_ROBOT="$<TARGET_FILE:aldmp_sim_robot>"
  LCM_LOGGER="${_aldmp_lcm_prefix}/bin/lcm-logger"
  JAVA="${Java_JAVA_EXECUTABLE}"
  LCM_JAR="${ALDMP_LCM_JAR}"
  LCMTYPES_JAR="${ALDMP_LCMTYPES_JAR}"
  DECODE_JAR="${_aldmp_decode_jar}")
aldmp_target_warnings(aldmp_daemon_tests)
# Serial: the process tests measure a real-time rate, which a CPU-heavy test beside them on a
# 2-core machine would starve. Under the sanitizers the rate itself is not asserted (the
# instrumented daemon is no real-time program); everything else is.
if(ALDMP_SANITIZE)
  target_compile_definitions(aldmp_daemon_tests PRIVATE ALDMP_SANITIZED=1)
endif()
gtest_discover_tests(aldmp_daemon_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS daemon TIMEOUT 120 RUN_SERIAL TRUE)
