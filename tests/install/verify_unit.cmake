# The installed systemd unit: installed into a scratch prefix, it names that install's
# programs and configuration, and `systemd-analyze verify` accepts it (executables present,
# every directive known). The sysusers.d entry and the configuration come with it.
# -DBUILD_DIR=... -DWORK_DIR=...
file(REMOVE_RECURSE "${WORK_DIR}")
execute_process(COMMAND ${CMAKE_COMMAND} --install "${BUILD_DIR}" --prefix "${WORK_DIR}/prefix"
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "install failed (${rc}):\n${out}\n${err}")
endif()
set(unit "${WORK_DIR}/prefix/lib/systemd/system/aldmpd.service")
foreach(file "${unit}" "${WORK_DIR}/prefix/lib/sysusers.d/aldmp.conf" "${WORK_DIR}/prefix/etc/aldmp/aldmpd.yaml")
  if(NOT EXISTS "${file}")
    message(FATAL_ERROR "not installed: ${file}")
  endif()
endforeach()
file(READ "${unit}" text)
foreach(expected "Type=notify" "WatchdogSec=" "User=aldmp" "NoNewPrivileges=yes" "ProtectSystem=strict"
        "ExecStart=${WORK_DIR}/prefix/bin/aldmpd --config ${WORK_DIR}/prefix/etc/aldmp/aldmpd.yaml")
  string(FIND "${text}" "${expected}" at)
  if(at LESS 0)
    message(FATAL_ERROR "the unit lacks '${expected}':\n${text}")
  endif()
endforeach()
find_program(analyze systemd-analyze REQUIRED)
execute_process(COMMAND "${analyze}" verify "${unit}" RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT err STREQUAL "")
  message(FATAL_ERROR "systemd-analyze verify ${unit} (${rc}):\n${out}\n${err}")
endif()
message(STATUS "systemd-analyze verify: clean")
file(REMOVE_RECURSE "${WORK_DIR}")
