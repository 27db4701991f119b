add_library(aldmp
  basis.cpp
  demonstration.cpp
  envelope.cpp
  fit.cpp
  generalize.cpp
  lcm_log.cpp
  least_squares.cpp
  ode_solver.cpp
  path.cpp
  pose.cpp
  pose_io.cpp
  pose_rollout.cpp
  pose_stepper.cpp
  primitive.cpp
  primitive_io.cpp
  quaternion.cpp
  rollout.cpp
  spatial_scaling.cpp
  stepper.cpp
  stepper/dynamics.cpp
  stepper/goal_filter.cpp
  stepper/look_ahead.cpp
  stepper/model.cpp
  stepper/offset_blend.cpp
  stepper/reference_table.cpp
  stepper/speed_ramp.cpp
  stepper/timing_table.cpp
)
add_library(aldmp::aldmp ALIAS aldmp)
target_include_directories(aldmp PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# The Stepper's parts (src/stepper/*.hpp) are internal headers.
target_include_directories(aldmp PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(aldmp
  PUBLIC Eigen3::Eigen
  PRIVATE SUNDIALS::arkode SUNDIALS::cvode SUNDIALS::nvecserial yaml-cpp::yaml-cpp)
target_compile_features(aldmp PUBLIC cxx_std_17)
set_target_properties(aldmp PROPERTIES POSITION_INDEPENDENT_CODE ON
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
aldmp_target_warnings(aldmp)

include(CMakePackageConfigHelpers)
install(TARGETS aldmp EXPORT aldmpTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/aldmp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT aldmpTargets NAMESPACE aldmp:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/aldmp)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/aldmpConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/aldmpConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/aldmp)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/aldmpConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/aldmpConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/aldmpConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/aldmp)
