# The paper-reproduction experiments (experiments/, docs/reproduction.md) at a reduced size, with
# the claims they stand for asserted. They run the aldmp package in the project venv's Python
# (ALDMP_PYTHON: numpy, scikit-learn, matplotlib from requirements.txt, aldmp from
# scripts/setup.sh); a missing venv or package fails the test with a message, it is never skipped.
set(ALDMP_EXPERIMENTS_PYTHON "${ALDMP_PYTHON}")
foreach(experiment fig1 recognition)
  add_test(NAME experiments.${experiment}
    COMMAND ${ALDMP_EXPERIMENTS_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_${experiment}.py
            --aldmp $<TARGET_FILE:aldmp_cli>
            --work-dir ${CMAKE_CURRENT_BINARY_DIR}/${experiment})
  set_tests_properties(experiments.${experiment} PROPERTIES TIMEOUT 300 LABELS experiments)
endforeach()
