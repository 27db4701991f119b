# Benchmarks (Google Benchmark). Results and the commands that produced them: docs/benchmarks.md.
add_executable(aldmp_bench_core bench_core.cpp)
target_link_libraries(aldmp_bench_core PRIVATE aldmp::aldmp benchmark::benchmark)
aldmp_target_warnings(aldmp_bench_core)
foreach(area cli daemon)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
