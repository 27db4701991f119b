# The README's C++ example, built with the project (and against an install in the tests).
add_executable(aldmp_quickstart quickstart.cpp)
target_link_libraries(aldmp_quickstart PRIVATE aldmp::aldmp)
aldmp_target_warnings(aldmp_quickstart)
add_executable(aldmp_reproduction_report reproduction_report.cpp)
target_link_libraries(aldmp_reproduction_report PRIVATE aldmp::aldmp)
aldmp_target_warnings(aldmp_reproduction_report)
