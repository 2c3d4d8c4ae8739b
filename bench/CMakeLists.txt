# rangepose_bench: Google Benchmark timings of the global initializers
# (globalinit_bench.cc) and of the whole rangepose::Estimate pipeline and of a
# plain multi-start Ceres baseline (estimator_bench.cc).
#   rangepose_bench --benchmark_filter=BM_SdWlsSolve/
#   rangepose_bench --benchmark_filter='Estimate|MultiStart'
# The random instances and the two-robot simulator (BM_EstimateWithOdometry)
# are shared with the tests: rangepose::testing (testing/), which the
# top-level CMakeLists.txt adds whenever the benchmarks are on.
add_executable(rangepose_bench globalinit_bench.cc estimator_bench.cc)
target_link_libraries(rangepose_bench PRIVATE rangepose::testing
                      rangepose::globalinit rangepose::solvers
                      benchmark::benchmark)
# BM_EstimateProblemFile (problem_file_bench.cc) reads the CLI's input
# documents; bench/python_overhead.py uses it to time the Python binding
# against the same problems in C++.
if(TARGET rangepose_cli_estimate)
  target_sources(rangepose_bench PRIVATE problem_file_bench.cc)
  target_link_libraries(rangepose_bench PRIVATE rangepose_cli_estimate)
endif()

# rangepose_team_bench: EstimateTeam (BM_TeamEstimate/robots:M) and the plain
# joint Ceres problem from random starts (BM_TeamMultiStartBaseline).
add_executable(rangepose_team_bench team_bench.cc)
target_link_libraries(rangepose_team_bench PRIVATE rangepose::testing
                      rangepose::solvers benchmark::benchmark)

# rangepose_online_bench: OnlineEstimator::Update after each new range
# (BM_OnlineUpdate/window:W; counters median_ms, p90_ms, full_fraction).
add_executable(rangepose_online_bench online_bench.cc)
target_link_libraries(rangepose_online_bench PRIVATE rangepose::testing
                      rangepose::solvers benchmark::benchmark)
