# Tests of examples/monte_carlo (the seed paper's Sec. V, Fig. 3 and Fig. 4).
# Included from tests/examples/CMakeLists.txt; the helper script is found
# through this file's directory.
if(TARGET monte_carlo)
  set(_mc_dir ${CMAKE_CURRENT_BINARY_DIR}/monte_carlo_test_out)
  set(_mc_script ${CMAKE_CURRENT_LIST_DIR}/monte_carlo_outputs.cmake)
  # PNGs are expected when gnuplot is there (scripts/install_deps.sh installs
  # gnuplot-nox); without it the example still writes the CSV files.
  find_program(RANGEPOSE_GNUPLOT gnuplot)
  if(RANGEPOSE_GNUPLOT)
    set(_mc_png ON)
  else()
    set(_mc_png OFF)
  endif()
  # Short mode: 500 trials at three noise levels into a fresh directory.
  # --check fails when a CSV field is not finite, a PNG is missing, or the
  # linear / SD-WLS median error ratio is not above 1 at sigma = 0.05 (fixed
  # seed, deterministic).
  add_test(NAME example_monte_carlo_short
           COMMAND ${CMAKE_COMMAND} -DMODE=run -DEXE=$<TARGET_FILE:monte_carlo>
                   -DDIR=${_mc_dir} -P ${_mc_script})
  set_tests_properties(example_monte_carlo_short PROPERTIES
    FIXTURES_SETUP monte_carlo_outputs TIMEOUT 300)
  # The files the short run must leave behind.
  add_test(NAME example_monte_carlo_outputs
           COMMAND ${CMAKE_COMMAND} -DMODE=files -DDIR=${_mc_dir}
                   -DPNG=${_mc_png} -P ${_mc_script})
  set_tests_properties(example_monte_carlo_outputs PROPERTIES
    FIXTURES_REQUIRED monte_carlo_outputs)
  # The results do not depend on the number of threads.
  add_test(NAME example_monte_carlo_threads
           COMMAND ${CMAKE_COMMAND} -DMODE=threads
                   -DEXE=$<TARGET_FILE:monte_carlo>
                   -DDIR=${CMAKE_CURRENT_BINARY_DIR}/monte_carlo_threads_out
                   -P ${_mc_script})
  add_test(NAME example_monte_carlo_help COMMAND monte_carlo --help)
  set_tests_properties(example_monte_carlo_help PROPERTIES
    PASS_REGULAR_EXPRESSION "--sigmas")
  # Bad command lines exit with status 2.
  add_test(NAME example_monte_carlo_bad_flags
           COMMAND ${CMAKE_COMMAND} -DMODE=bad_flags
                   -DEXE=$<TARGET_FILE:monte_carlo>
                   -DDIR=${CMAKE_CURRENT_BINARY_DIR}/monte_carlo_bad_out
                   -P ${_mc_script})
endif()
