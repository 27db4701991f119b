# The via-point generalization experiment (issue 6) on a reduced library: 3 x 3 demonstrations,
# 4 held-out via points. Asserts that the AL-DMP path error is at most half the DMP's and that
# it passes closer to the via points. Through the aldmp package (ALDMP_PYTHON, tests/CMakeLists.txt).
add_test(NAME experiments.generalization
  COMMAND ${ALDMP_PYTHON} ${PROJECT_SOURCE_DIR}/experiments/generalization.py
          --out ${CMAKE_CURRENT_BINARY_DIR}/out --grid 3 --no-plot --check)
set_tests_properties(experiments.generalization PROPERTIES LABELS experiments TIMEOUT 300)
