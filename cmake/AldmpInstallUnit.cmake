# Runs at install time (install(SCRIPT)): writes the systemd unit with the paths of this
# install (so `cmake --install --prefix P` gives a unit for P), and creates the system user
# with systemd-sysusers when installing as root into a system prefix (/usr, /usr/local) with no
# DESTDIR. Inputs: ALDMP_UNIT_TEMPLATE, ALDMP_SYSUSERS, ALDMP_BINDIR, ALDMP_SYSCONFDIR (relative
# or absolute).
foreach(_dir ALDMP_BINDIR ALDMP_SYSCONFDIR)
  if(IS_ABSOLUTE "${${_dir}}")
    set(_${_dir} "${${_dir}}")
  else()
    set(_${_dir} "${CMAKE_INSTALL_PREFIX}/${${_dir}}")
  endif()
endforeach()
set(ALDMP_UNIT_BINDIR "${_ALDMP_BINDIR}")
set(ALDMP_UNIT_SYSCONFDIR "${_ALDMP_SYSCONFDIR}")
set(_unit "$ENV{DESTDIR}${CMAKE_INSTALL_PREFIX}/lib/systemd/system/aldmpd.service")
configure_file("${ALDMP_UNIT_TEMPLATE}" "${_unit}" @ONLY)
message(STATUS "Installing: ${_unit}")
set(_sysusers "$ENV{DESTDIR}${CMAKE_INSTALL_PREFIX}/lib/sysusers.d/aldmp.conf")
file(INSTALL "${ALDMP_SYSUSERS}" DESTINATION "$ENV{DESTDIR}${CMAKE_INSTALL_PREFIX}/lib/sysusers.d"
     RENAME aldmp.conf)
execute_process(COMMAND id -u OUTPUT_VARIABLE _uid OUTPUT_STRIP_TRAILING_WHITESPACE)
if("$ENV{DESTDIR}" STREQUAL "" AND _uid STREQUAL "0" AND CMAKE_INSTALL_PREFIX MATCHES "^/usr(/local)?$")
  find_program(_sysusers_tool systemd-sysusers)
  if(_sysusers_tool)
    execute_process(COMMAND "${_sysusers_tool}" "${_sysusers}" RESULT_VARIABLE _rc)
    message(STATUS "systemd-sysusers ${_sysusers}: ${_rc}")
  endif()
else()
  message(STATUS "The user 'aldmp' is made by systemd-sysusers ${_sysusers} (as root, on the target)")
endif()
