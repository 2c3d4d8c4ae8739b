# Tests of examples/outlier_evaluation (the outlier rejection stage).
# Included from tests/examples/CMakeLists.txt.
if(TARGET outlier_evaluation)
  # CI mode: 100 trials at 20 % and 40 % NLOS ranges; --check fails unless
  # the estimate is within 3 sigma of the outlier-free one in >= 99 % (20 %)
  # and >= 90 % (40 %) of the trials (fixed seed, deterministic).
  add_test(NAME example_outlier_evaluation_short
           COMMAND outlier_evaluation --trials=100 --fractions=0.2,0.4
                   --check)
  set_tests_properties(example_outlier_evaluation_short PROPERTIES
    TIMEOUT 300)
  add_test(NAME example_outlier_evaluation_help
           COMMAND outlier_evaluation --help)
  set_tests_properties(example_outlier_evaluation_help PROPERTIES
    PASS_REGULAR_EXPRESSION "--inlier_probability")
  # A bad command line must fail.
  add_test(NAME example_outlier_evaluation_bad_flag
           COMMAND outlier_evaluation --fractions=1.5)
  set_tests_properties(example_outlier_evaluation_bad_flag PROPERTIES
    WILL_FAIL TRUE)
endif()
