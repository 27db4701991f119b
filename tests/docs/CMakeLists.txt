# Every command line of README.md and docs/*.md, run as written against this build
# (run_doc_commands.py says how, and how a block is marked not run or slow).
find_package(Python3 REQUIRED COMPONENTS Interpreter)
set(_aldmp_docs_command ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/run_doc_commands.py
    --source ${PROJECT_SOURCE_DIR} --build ${PROJECT_BINARY_DIR})
add_test(NAME docs.commands
  COMMAND ${_aldmp_docs_command} --work ${CMAKE_CURRENT_BINARY_DIR}/work)
# The README's commands rerun scripts/setup.sh, which reinstalls the Python package into the
# project venv when the sources changed: never beside python.pytest, which imports it.
set_tests_properties(docs.commands PROPERTIES LABELS docs TIMEOUT 900 SKIP_RETURN_CODE 77
                     RESOURCE_LOCK aldmp_project_venv)
# The measurements (minutes: benchmarks, latency next to cyclictest, 10 min of RSS): only with
# `ctest -C slow -R docs.commands_slow`.
add_test(NAME docs.commands_slow CONFIGURATIONS slow
  COMMAND ${_aldmp_docs_command} --work ${CMAKE_CURRENT_BINARY_DIR}/work-slow --slow)
set_tests_properties(docs.commands_slow PROPERTIES LABELS "docs;slow" TIMEOUT 3600 SKIP_RETURN_CODE 77)
# docs/design.md "The parts" names every source file of the folders it lists, and nothing else.
add_test(NAME docs.parts
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_parts.py ${PROJECT_SOURCE_DIR})
set_tests_properties(docs.parts PROPERTIES LABELS docs)
