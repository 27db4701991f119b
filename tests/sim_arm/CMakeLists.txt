# pytest of aldmp_sim_arm (tools/sim_arm, docs/sim_arm.md): the program as a separate process
# against a controller of the test's own and against the real aldmpd in its driver modes
# (test_aldmpd_on_arm.py), over tcpq through LCM's hub on 127.0.0.1 (no multicast). The project
# venv's Python (pybullet, lcm) with this build's generated Drake LCM types and programs. A
# missing venv or module fails the test; nothing is skipped.
if(NOT ALDMP_SANITIZE)
  add_test(NAME sim_arm.pytest
    COMMAND ${ALDMP_PYTHON} -m pytest -q -p no:cacheprovider
            --basetemp=${CMAKE_CURRENT_BINARY_DIR}/pytest ${CMAKE_CURRENT_SOURCE_DIR}
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  # The venv's lock: docs.commands reruns scripts/setup.sh, which reinstalls into it.
  set_tests_properties(sim_arm.pytest PROPERTIES LABELS sim_arm TIMEOUT 300
    ENVIRONMENT "PYTHONPATH=${ALDMP_LCM_PYTHON_PATH};ALDMP_SIM_ARM=${PROJECT_SOURCE_DIR}/tools/sim_arm/aldmp_sim_arm.py;ALDMPD=$<TARGET_FILE:aldmpd>;ALDMP_CLI=$<TARGET_FILE:aldmp_cli>"
    RESOURCE_LOCK aldmp_project_venv)
endif()
