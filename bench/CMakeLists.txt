# Benchmarks (Google Benchmark). Results and the commands that produced them: docs/benchmarks.md.
add_executable(aldmp_bench_core bench_core.cpp)
target_link_libraries(aldmp_bench_core PRIVATE aldmp::aldmp benchmark::benchmark)
aldmp_target_warnings(aldmp_bench_core)
# Poses (issue 15): PoseStepper tick against the chart's Stepper tick, fit_pose.
add_executable(aldmp_bench_pose bench_pose.cpp)
target_link_libraries(aldmp_bench_pose PRIVATE aldmp::aldmp benchmark::benchmark)
target_compile_definitions(aldmp_bench_pose PRIVATE ALDMP_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
aldmp_target_warnings(aldmp_bench_pose)
# Timing accuracy on synthetic demonstrations (issue 11): a report, not a speed benchmark.
add_executable(aldmp_timing_accuracy timing_accuracy.cpp)
target_link_libraries(aldmp_timing_accuracy PRIVATE aldmp::aldmp)
target_include_directories(aldmp_timing_accuracy PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
aldmp_target_warnings(aldmp_timing_accuracy)
# Hand-guided-like recordings (issue 24): a report, not a speed benchmark.
add_executable(aldmp_handguided handguided.cpp)
target_link_libraries(aldmp_handguided PRIVATE aldmp::aldmp)
target_include_directories(aldmp_handguided PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
aldmp_target_warnings(aldmp_handguided)
# Spatial scaling over issue 25's goal grid: a report, not a speed benchmark.
add_executable(aldmp_goal_grid goal_grid.cpp)
target_link_libraries(aldmp_goal_grid PRIVATE aldmp::aldmp)
target_include_directories(aldmp_goal_grid PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
aldmp_target_warnings(aldmp_goal_grid)
foreach(area cli daemon)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
