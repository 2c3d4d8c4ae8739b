# Runnable example programs (the rangepose CLI itself lives in cli/). They
# land in build/bin.

# The top-level CMakeLists.txt adds common/ (the examples' helpers) and
# testing/ (rangepose::testing: the two-robot simulator and the random
# instances, shared with the tests and the benchmarks) before this directory.

# A user's own ceres::Problem with two pose chains, rangepose's seed and
# range factors, and the relative pose's marginal covariance. Uses only the
# installed headers: tests/consumer builds the same file against an
# installed package.
add_executable(embed_in_slam_backend embed_in_slam_backend.cc)
target_link_libraries(embed_in_slam_backend PRIVATE rangepose::rangepose)
include(${CMAKE_CURRENT_SOURCE_DIR}/monte_carlo.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/mrclam.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/upf_rpe.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/two_robot_experiment.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/outlier_evaluation.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/team.cmake)
# The NEES of EstimateStream over many simulated logs (docs/streams.md).
add_executable(stream_consistency stream_consistency.cc)
target_link_libraries(stream_consistency PRIVATE rangepose::solvers
  rangepose::testing rangepose_example_flags)
# A simulated log as a stream document (examples/data/stream_three_robots.json).
add_executable(simulate_stream simulate_stream.cc)
target_link_libraries(simulate_stream PRIVATE rangepose::testing
  rangepose_cli_team rangepose_example_flags)
