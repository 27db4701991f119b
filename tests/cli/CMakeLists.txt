# End-to-end tests of the aldmp program: they run the real binary.
add_executable(aldmp_cli_test cli_test.cpp)
target_link_libraries(aldmp_cli_test PRIVATE aldmp::aldmp GTest::gtest_main)
target_compile_definitions(aldmp_cli_test PRIVATE
  ALDMP_CLI="$<TARGET_FILE:aldmp_cli>"
  ALDMP_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
  ALDMP_CLI_HAS_LCM=$<BOOL:${ALDMP_BUILD_LCM}>)
add_dependencies(aldmp_cli_test aldmp_cli)
aldmp_target_warnings(aldmp_cli_test)
gtest_discover_tests(aldmp_cli_test DISCOVERY_TIMEOUT 30)
