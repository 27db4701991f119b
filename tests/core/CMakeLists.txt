add_executable(aldmp_core_tests
  test_basis.cpp
  test_demonstration.cpp
  test_envelope.cpp
  test_fit.cpp
  test_generalize.cpp
  test_handguided.cpp
  test_io.cpp
  test_least_squares.cpp
  test_noise.cpp
  test_pose.cpp
  test_pose_stepper.cpp
  test_spatial_scaling.cpp
  test_stepper.cpp
  test_stepper_properties.cpp
  test_timing.cpp)
target_link_libraries(aldmp_core_tests PRIVATE aldmp::aldmp aldmp_allocation_counter GTest::gtest_main)
# test_least_squares.cpp tests the library's private src/least_squares.hpp.
target_include_directories(aldmp_core_tests PRIVATE ${PROJECT_SOURCE_DIR}/src)
# ALDMP_DOCS_DIR: the state-machine test reads docs/design.md's table.
target_compile_definitions(aldmp_core_tests PRIVATE ALDMP_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
  ALDMP_DOCS_DIR="${PROJECT_SOURCE_DIR}/docs")
aldmp_target_warnings(aldmp_core_tests)
gtest_discover_tests(aldmp_core_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS core)
