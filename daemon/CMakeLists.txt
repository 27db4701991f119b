# aldmpd, the real-time executive over LCM (docs/daemon.md): a thin program over
# aldmp_executive (executive/).
add_executable(aldmpd aldmpd.cpp)
target_link_libraries(aldmpd PRIVATE aldmp_executive)
aldmp_target_warnings(aldmpd)
set_property(TARGET aldmpd PROPERTY
  INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}" ${ALDMP_PROGRAM_INSTALL_RPATH})
install(TARGETS aldmpd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# Tick compute time of a 7-DOF, N = 50 primitive (docs/daemon.md, "Measured").
add_executable(aldmpd_bench_tick bench_tick.cpp)
target_link_libraries(aldmpd_bench_tick PRIVATE aldmp_executive)
target_compile_definitions(aldmpd_bench_tick PRIVATE
  ALDMP_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
aldmp_target_warnings(aldmpd_bench_tick)
