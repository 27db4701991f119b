# Test support shared by the test binaries.
add_library(aldmp_allocation_counter STATIC allocation_counter.cpp)
target_include_directories(aldmp_allocation_counter PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
aldmp_target_warnings(aldmp_allocation_counter)
