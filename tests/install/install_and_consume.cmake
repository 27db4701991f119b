# Installs the build tree into a scratch prefix, builds examples/consumer against it with
# find_package(aldmp), and runs the result on a bundled demonstration.
# -DBUILD_DIR=... -DSOURCE_DIR=... -DWORK_DIR=... [-DCONSUMER_FLAGS=...]
file(REMOVE_RECURSE "${WORK_DIR}")
file(MAKE_DIRECTORY "${WORK_DIR}")
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
  set(last_output "${out}" PARENT_SCOPE)
endfunction()
run(${CMAKE_COMMAND} --install "${BUILD_DIR}" --prefix "${WORK_DIR}/prefix" --component Unspecified)
# Every installed header compiles on its own against the install (and the installed
# library's dependencies): the installed headers are exactly the installed library's API.
file(GLOB_RECURSE installed_headers RELATIVE "${WORK_DIR}/prefix/include" "${WORK_DIR}/prefix/include/*.hpp")
list(LENGTH installed_headers header_count)
if(header_count LESS 5)
  message(FATAL_ERROR "only ${header_count} headers installed")
endif()
foreach(header IN LISTS installed_headers)
  if(header MATCHES "executive|daemon_config|realtime|spsc_queue|timing|limits")
    message(FATAL_ERROR "an executive header is installed: ${header}")
  endif()
  file(WRITE "${WORK_DIR}/header_check.cpp" "#include \"${header}\"\nint main() { return 0; }\n")
  run(c++ -std=c++17 -fsyntax-only -I${WORK_DIR}/prefix/include -I/usr/include/eigen3
      "${WORK_DIR}/header_check.cpp")
endforeach()
message(STATUS "${header_count} installed headers compile on their own")
# CONSUMER_FLAGS: the sanitizer flags when the installed library was built with them.
run(${CMAKE_COMMAND} -S "${SOURCE_DIR}/examples/consumer" -B "${WORK_DIR}/build" -G Ninja
    -DCMAKE_PREFIX_PATH=${WORK_DIR}/prefix -DCMAKE_BUILD_TYPE=Release
    "-DCMAKE_CXX_FLAGS=${CONSUMER_FLAGS}" "-DCMAKE_EXE_LINKER_FLAGS=${CONSUMER_FLAGS}")
run(${CMAKE_COMMAND} --build "${WORK_DIR}/build")
run("${WORK_DIR}/build/quickstart" "${SOURCE_DIR}/data/curve2d.csv" "${WORK_DIR}/curve2d.yaml")
if(NOT last_output MATCHES "finished at t = ")
  message(FATAL_ERROR "unexpected output: ${last_output}")
endif()
message(STATUS "consumer ran: ${last_output}")
file(REMOVE_RECURSE "${WORK_DIR}")
