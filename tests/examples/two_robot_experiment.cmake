# Tests of examples/two_robot_experiment (the seed paper's Sec. VI, Fig. 5).
# Included from tests/examples/CMakeLists.txt; the helper script is found
# through this file's directory.
if(TARGET two_robot_experiment)
  set(_tre_dir ${CMAKE_CURRENT_BINARY_DIR}/two_robot_experiment_test_out)
  set(_tre_script ${CMAKE_CURRENT_LIST_DIR}/two_robot_experiment_outputs.cmake)
  # PNGs are expected when gnuplot is there (scripts/install_deps.sh installs
  # gnuplot-nox); without it the example still writes the CSV files.
  find_program(RANGEPOSE_GNUPLOT gnuplot)
  if(RANGEPOSE_GNUPLOT)
    set(_tre_png ON)
  else()
    set(_tre_png OFF)
  endif()
  # Short mode: 200 runs (N = 4..7) into a fresh directory. --check fails when
  # a CSV field is not finite, a PNG is missing, a method fails in more than
  # 10 % of the runs, the refined median error exceeds 1.15 times SD-WLS
  # pass 1's at N = 7, the linear one is not above 1.3 times SD-WLS pass 1's
  # at N >= 5, or the truth is inside the refined 3-sigma bounds in less than
  # 85 % of the runs at N >= 5 (fixed seed, deterministic).
  add_test(NAME example_two_robot_experiment_short
           COMMAND ${CMAKE_COMMAND} -DMODE=run
                   -DEXE=$<TARGET_FILE:two_robot_experiment>
                   -DDIR=${_tre_dir} -P ${_tre_script})
  set_tests_properties(example_two_robot_experiment_short PROPERTIES
    FIXTURES_SETUP two_robot_experiment_outputs TIMEOUT 120)
  # The files the short run must leave behind.
  add_test(NAME example_two_robot_experiment_outputs
           COMMAND ${CMAKE_COMMAND} -DMODE=files -DDIR=${_tre_dir}
                   -DPNG=${_tre_png} -P ${_tre_script})
  set_tests_properties(example_two_robot_experiment_outputs PROPERTIES
    FIXTURES_REQUIRED two_robot_experiment_outputs)
  # The results do not depend on the number of threads.
  add_test(NAME example_two_robot_experiment_threads
           COMMAND ${CMAKE_COMMAND} -DMODE=threads
                   -DEXE=$<TARGET_FILE:two_robot_experiment>
                   -DDIR=${CMAKE_CURRENT_BINARY_DIR}/two_robot_experiment_threads_out
                   -P ${_tre_script})
  add_test(NAME example_two_robot_experiment_help
           COMMAND two_robot_experiment --help)
  set_tests_properties(example_two_robot_experiment_help PROPERTIES
    PASS_REGULAR_EXPRESSION "--max_measurements")
  # Bad command lines exit with status 2.
  add_test(NAME example_two_robot_experiment_bad_flags
           COMMAND ${CMAKE_COMMAND} -DMODE=bad_flags
                   -DEXE=$<TARGET_FILE:two_robot_experiment>
                   -DDIR=${CMAKE_CURRENT_BINARY_DIR}/two_robot_experiment_bad_out
                   -P ${_tre_script})
endif()
