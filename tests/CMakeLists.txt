include(GoogleTest)
# The Python of the Python tests (tests/experiments, tests/python): the project venv, where
# scripts/setup.sh installs the requirements and the aldmp package.
set(ALDMP_PYTHON "${PROJECT_SOURCE_DIR}/.venv/bin/python" CACHE FILEPATH
    "Python with the requirements and the aldmp package installed, for the Python tests")
add_subdirectory(support)
add_subdirectory(core)
add_subdirectory(cli)
add_subdirectory(install)
add_subdirectory(experiments)
if(ALDMP_BUILD_LCM)
  add_subdirectory(daemon)
  add_subdirectory(teach)
  add_subdirectory(docs)
  add_subdirectory(sim_arm)
endif()
add_subdirectory(generalization)
add_subdirectory(python)
add_subdirectory(fuzz)
