# Tests of examples/: the two-robot simulator (two_robot_simulation_test; it
# is in testing/, rangepose::testing, which every test links) and the example
# programs, each run with ctest (it must exit with status 0).
rangepose_add_gtest(${CMAKE_CURRENT_SOURCE_DIR}/two_robot_simulation_test.cc)

if(TARGET embed_in_slam_backend)
  # The default run, and the whole-pipeline seed, with a truth check: the
  # truth must be inside the 3-sigma bounds (fixed seeds, so deterministic).
  add_test(NAME example_embed_in_slam_backend
           COMMAND embed_in_slam_backend --check)
  add_test(NAME example_embed_in_slam_backend_estimate
           COMMAND embed_in_slam_backend --check --init=estimate --seed=2
                   --num_measurements=30)
  add_test(NAME example_embed_in_slam_backend_large
           COMMAND embed_in_slam_backend --check --seed=3
                   --num_measurements=1000)
  add_test(NAME example_embed_in_slam_backend_help
           COMMAND embed_in_slam_backend --help)
  set_tests_properties(example_embed_in_slam_backend_help PROPERTIES
    PASS_REGULAR_EXPRESSION "--num_measurements")
  # A bad command line must fail.
  add_test(NAME example_embed_in_slam_backend_bad_flag
           COMMAND embed_in_slam_backend --num_measurements=2)
  set_tests_properties(example_embed_in_slam_backend_bad_flag PROPERTIES
    WILL_FAIL TRUE)
endif()
include(${CMAKE_CURRENT_SOURCE_DIR}/monte_carlo.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/mrclam.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/upf_rpe.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/two_robot_experiment.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/outlier_evaluation.cmake)

if(TARGET clean_rejection)
  # The clean-data measurement, short, with its targets checked (fixed
  # seeds); the full one is 1000 trials per N (README, docs/pipeline.md).
  add_test(NAME example_clean_rejection_short
           COMMAND clean_rejection --trials=100 --sizes=8,30,100 --check)
  add_test(NAME example_clean_rejection_odometry_short
           COMMAND clean_rejection --trials=20 --sizes=8,30,100 --odometry
                   --check)
  add_test(NAME example_clean_rejection_bad_flag
           COMMAND clean_rejection --sizes=2)
  set_tests_properties(example_clean_rejection_bad_flag PROPERTIES
    WILL_FAIL TRUE)
endif()
