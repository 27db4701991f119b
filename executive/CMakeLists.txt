# aldmp_executive: the library aldmpd is made of, between the core (aldmp::aldmp) and the
# program (daemon/): the tick (Executive), its LCM side (ExecutiveNode), the robot loop,
# configuration, limits, real-time setup and tick timing. Its headers are private to this
# build (they include generated LCM headers); the library is not installed.
add_library(aldmp_executive STATIC
  src/auth.cpp
  src/daemon_config.cpp
  src/executive_core.cpp
  src/joint_mode.cpp
  src/robot_loop.cpp
  src/supervisor.cpp
  src/executive_node.cpp
  src/lcm_url.cpp
  src/drake_driver.cpp
  src/driver_clock.cpp
  src/pose_mode.cpp
  src/pose_intake.cpp
  src/pose_node.cpp
  src/setpoint_sender.cpp
  src/limits.cpp
  src/realtime.cpp
  src/systemd_notify.cpp
  src/tick_timing.cpp
)
target_include_directories(aldmp_executive PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  # The core's header-only YAML value reader (file:line: key: problem), shared with primitive_io.
  PRIVATE ${PROJECT_SOURCE_DIR}/src)
# Command authentication (src/auth.cpp): HMAC-SHA-256 and the OS CSPRNG from Debian's libsodium.
find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium>=1.0.18)
target_link_libraries(aldmp_executive
  PUBLIC aldmp::aldmp aldmp_lcmtypes lcm Threads::Threads
  PRIVATE yaml-cpp::yaml-cpp PkgConfig::SODIUM)
aldmp_target_warnings(aldmp_executive)
