# Teach and repeat (docs/cli.md): aldmp fit on LCM logs, the rest rule (tools/teach.cpp,
# compiled in), and aldmp record against aldmp_sim_robot --guide over udpm in the private network
# namespace of the test process (the daemon tests' enter_private_network).
add_executable(aldmp_teach_tests
  test_teach.cpp
  ${PROJECT_SOURCE_DIR}/tools/teach.cpp
  ${PROJECT_SOURCE_DIR}/tests/daemon/main.cpp
  ${PROJECT_SOURCE_DIR}/tests/daemon/daemon_test_util.cpp)
target_include_directories(aldmp_teach_tests PRIVATE ${PROJECT_SOURCE_DIR}/tools)
target_link_libraries(aldmp_teach_tests PRIVATE aldmp_executive GTest::gtest)
target_compile_definitions(aldmp_teach_tests PRIVATE
  ALDMP_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
  ALDMP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  ALDMP_CLI="$<TARGET_FILE:aldmp_cli>"
  ALDMP_SIM_ROBOT="$<TARGET_FILE:aldmp_sim_robot>")
add_dependencies(aldmp_teach_tests aldmp_cli aldmp_sim_robot)
aldmp_target_warnings(aldmp_teach_tests)
gtest_discover_tests(aldmp_teach_tests DISCOVERY_TIMEOUT 30 PROPERTIES LABELS teach TIMEOUT 120)
