# aldmpd, the real-time executive over LCM (docs/daemon.md), and the library it is made of.
# aldmp_executive: the tick (Executive), its LCM side (ExecutiveNode), configuration and
# real-time setup. Tests link it; aldmpd.cpp is only the program around it.
add_library(aldmp_executive STATIC
  ${PROJECT_SOURCE_DIR}/src/executive.cpp
  ${PROJECT_SOURCE_DIR}/src/executive_node.cpp
  ${PROJECT_SOURCE_DIR}/src/daemon_config.cpp
  ${PROJECT_SOURCE_DIR}/src/limits.cpp
  ${PROJECT_SOURCE_DIR}/src/realtime.cpp
  ${PROJECT_SOURCE_DIR}/src/timing.cpp
)
target_link_libraries(aldmp_executive
  PUBLIC aldmp::aldmp aldmp_lcmtypes lcm Threads::Threads
  PRIVATE yaml-cpp::yaml-cpp)
aldmp_target_warnings(aldmp_executive)

add_executable(aldmpd aldmpd.cpp)
target_link_libraries(aldmpd PRIVATE aldmp_executive)
aldmp_target_warnings(aldmpd)
set_target_properties(aldmpd PROPERTIES INSTALL_RPATH_USE_LINK_PATH ON
  INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
install(TARGETS aldmpd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# Tick compute time of a 7-DOF, N = 50 primitive (docs/daemon.md, "Measured").
add_executable(aldmpd_bench_tick bench_tick.cpp)
target_link_libraries(aldmpd_bench_tick PRIVATE aldmp_executive)
target_compile_definitions(aldmpd_bench_tick PRIVATE
  ALDMP_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
aldmp_target_warnings(aldmpd_bench_tick)
