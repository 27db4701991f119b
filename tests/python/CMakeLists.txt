# pytest of the Python package (tests/python, docs/python.md), run on the package that
# scripts/setup.sh installs into the project venv (rerun it after changing the C++ sources),
# with this build's CLI and daemon. Not under the sanitizers: the installed module is not
# that build's. A missing venv, package or program fails the test; nothing is skipped.
if(NOT ALDMP_SANITIZE)
  set(_aldmp_pytest_env "ALDMP_CLI=$<TARGET_FILE:aldmp_cli>")
  set(_aldmp_pytest_skip)
  if(TARGET aldmpd)
    list(APPEND _aldmp_pytest_env "ALDMPD=$<TARGET_FILE:aldmpd>")
  else()
    set(_aldmp_pytest_skip --ignore=${CMAKE_CURRENT_SOURCE_DIR}/test_client.py)
  endif()
  add_test(NAME python.pytest
    COMMAND ${ALDMP_PYTHON} -m pytest -q -p no:cacheprovider
            --basetemp=${CMAKE_CURRENT_BINARY_DIR}/pytest ${_aldmp_pytest_skip}
            ${CMAKE_CURRENT_SOURCE_DIR}
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(python.pytest PROPERTIES LABELS python TIMEOUT 600
    ENVIRONMENT "${_aldmp_pytest_env}" RESOURCE_LOCK aldmp_project_venv)
endif()
