# find_package(aldmp) works on an install; the README example builds against it; the installed
# aldmp and aldmpd run.
add_test(NAME install.find_package_consumer
  COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
          -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer -DWITH_LCM=${ALDMP_BUILD_LCM}
          -DLIBDIR=${CMAKE_INSTALL_LIBDIR}
          "-DCONSUMER_FLAGS=$<$<BOOL:${ALDMP_SANITIZE}>:-fsanitize=address,undefined>"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/install_and_consume.cmake)
set_tests_properties(install.find_package_consumer PROPERTIES LABELS install TIMEOUT 300)
add_test(NAME examples.quickstart
  COMMAND aldmp_quickstart ${PROJECT_SOURCE_DIR}/data/curve2d.csv ${CMAKE_CURRENT_BINARY_DIR}/quickstart.yaml)
set_tests_properties(examples.quickstart PROPERTIES LABELS examples
  PASS_REGULAR_EXPRESSION "finished at t = [0-9.]+ s, \\|y - g\\| = [0-9.]+e-0[6-9]")
# The installed systemd unit passes systemd-analyze verify.
if(ALDMP_BUILD_LCM)
  add_test(NAME install.systemd_unit
    COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/unit
            -P ${CMAKE_CURRENT_SOURCE_DIR}/verify_unit.cmake)
  set_tests_properties(install.systemd_unit PROPERTIES LABELS install TIMEOUT 120)
endif()
