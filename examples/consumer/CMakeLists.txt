# A project outside aldmp that uses an installed aldmp through find_package (tests/install).
cmake_minimum_required(VERSION 3.22)
project(aldmp_consumer LANGUAGES C CXX)
find_package(aldmp 0.1 REQUIRED)
add_executable(quickstart ../quickstart.cpp)
target_link_libraries(quickstart PRIVATE aldmp::aldmp)
