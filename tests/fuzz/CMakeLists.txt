# Fuzzing of everything that parses outside input (issue 9, item 1): one libFuzzer target per
# input, each with a regression corpus under corpus/<target>/ (scripts/fuzz.sh runs them).
#   ALDMP_FUZZ=ON (clang only): the libFuzzer binaries aldmp_fuzz_<target>, with the library
#     instrumented for coverage and ASan + UBSan. A build folder of its own (build/fuzz).
#   Otherwise (any compiler): replay drivers aldmp_fuzz_replay_<target> that run every corpus
#     file through the same entry point, as ctest tests (label fuzz) of every pass.
option(ALDMP_FUZZ "Build the libFuzzer targets (clang; tests/fuzz, scripts/fuzz.sh)" OFF)

set(ALDMP_FUZZ_CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
set(ALDMP_FUZZ_GENERATED ${CMAKE_CURRENT_BINARY_DIR}/generated_corpus)
set(_aldmp_fuzz_sanitizers -fsanitize=address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer)

if(ALDMP_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "ALDMP_FUZZ needs clang (libFuzzer), got ${CMAKE_CXX_COMPILER_ID}: "
                        "configure with CC=clang-14 CXX=clang++-14 (scripts/fuzz.sh does)")
  endif()
  # Coverage feedback and sanitizers in the code under test, not only in the targets.
  foreach(_library aldmp aldmp_executive)
    if(TARGET ${_library})
      target_compile_options(${_library} PRIVATE -fsanitize=fuzzer-no-link ${_aldmp_fuzz_sanitizers})
    endif()
  endforeach()
endif()

# aldmp_fuzz_target(<name> <libraries>...): fuzz_<name>.cpp as a libFuzzer binary or a replay
# test over corpus/<name> (and the generated LCM seeds of <name>, if any).
function(aldmp_fuzz_target name)
  if(ALDMP_FUZZ)
    add_executable(aldmp_fuzz_${name} fuzz_${name}.cpp)
    target_compile_options(aldmp_fuzz_${name} PRIVATE -fsanitize=fuzzer ${_aldmp_fuzz_sanitizers})
    target_link_options(aldmp_fuzz_${name} PRIVATE -fsanitize=fuzzer ${_aldmp_fuzz_sanitizers})
    set(_target aldmp_fuzz_${name})
  else()
    add_executable(aldmp_fuzz_replay_${name} fuzz_${name}.cpp replay_main.cpp)
    set(_target aldmp_fuzz_replay_${name})
    set(_inputs ${ALDMP_FUZZ_CORPUS}/${name})
    if(name MATCHES "_command$|_status$|^robot_state$|^pose_target$")
      list(APPEND _inputs ${ALDMP_FUZZ_GENERATED}/${name})
    endif()
    add_test(NAME fuzz_replay_${name} COMMAND ${_target} ${_inputs})
    set_tests_properties(fuzz_replay_${name} PROPERTIES LABELS fuzz)
    if(name MATCHES "_command$|_status$|^robot_state$|^pose_target$")
      set_tests_properties(fuzz_replay_${name} PROPERTIES FIXTURES_REQUIRED aldmp_lcm_seeds)
    endif()
  endif()
  target_link_libraries(${_target} PRIVATE ${ARGN})
  aldmp_target_warnings(${_target})
endfunction()

aldmp_fuzz_target(primitive_yaml aldmp::aldmp)
aldmp_fuzz_target(demonstration_csv aldmp::aldmp)
aldmp_fuzz_target(library_yaml aldmp::aldmp)
if(ALDMP_BUILD_LCM)
  aldmp_fuzz_target(daemon_config aldmp_executive)
  aldmp_fuzz_target(target_command aldmp_executive)
  aldmp_fuzz_target(phase_command aldmp_executive)
  aldmp_fuzz_target(robot_state aldmp_executive)
  aldmp_fuzz_target(pose_target aldmp_executive)
  # The authentication of commands (a key, a session): signed, unsigned, altered, replayed.
  aldmp_fuzz_target(signed_command aldmp_executive)
  aldmp_fuzz_target(iiwa_status aldmp_executive)
  aldmp_fuzz_target(panda_status aldmp_executive)
  # LCM log files as `aldmp fit` reads them, with the status decoding of tools/teach.cpp.
  aldmp_fuzz_target(lcm_log aldmp_executive)
  if(ALDMP_FUZZ)
    set(_aldmp_lcm_log_target aldmp_fuzz_lcm_log)
  else()
    set(_aldmp_lcm_log_target aldmp_fuzz_replay_lcm_log)
  endif()
  target_sources(${_aldmp_lcm_log_target} PRIVATE ${PROJECT_SOURCE_DIR}/tools/teach.cpp)
  target_include_directories(${_aldmp_lcm_log_target} PRIVATE ${PROJECT_SOURCE_DIR}/tools)

  # The LCM seeds, from the generated types of this build (make_lcm_seeds.cpp).
  add_executable(aldmp_make_lcm_seeds make_lcm_seeds.cpp)
  target_link_libraries(aldmp_make_lcm_seeds PRIVATE aldmp_lcmtypes aldmp_executive)  # signing
  aldmp_target_warnings(aldmp_make_lcm_seeds)
  if(NOT ALDMP_FUZZ)
    add_test(NAME fuzz_lcm_seeds COMMAND aldmp_make_lcm_seeds ${ALDMP_FUZZ_GENERATED})
    set_tests_properties(fuzz_lcm_seeds PROPERTIES FIXTURES_SETUP aldmp_lcm_seeds LABELS fuzz)
  endif()
endif()
