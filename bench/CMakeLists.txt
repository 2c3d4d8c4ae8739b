# rangepose_bench: Google Benchmark timings of the global initializers and,
# when the Ceres layer is built, of the whole rangepose::Estimate pipeline and
# of a plain multi-start Ceres baseline (estimator_bench.cc).
#   rangepose_bench --benchmark_filter=BM_SdWlsSolve/
#   rangepose_bench --benchmark_filter='Estimate|MultiStart'
add_executable(rangepose_bench globalinit_bench.cc)
target_link_libraries(rangepose_bench PRIVATE rangepose::globalinit
                      benchmark::benchmark)
# Shares the random instance generator with the tests.
target_include_directories(rangepose_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests)
if(RANGEPOSE_WITH_CERES AND TARGET rangepose_solvers)
  target_sources(rangepose_bench PRIVATE estimator_bench.cc)
  target_link_libraries(rangepose_bench PRIVATE rangepose::solvers)
  # BM_EstimateWithOdometry uses the two-robot simulator (examples/common;
  # the top-level CMakeLists.txt adds it whenever the benchmarks are on).
  if(TARGET rangepose_simulation)
    target_link_libraries(rangepose_bench PRIVATE rangepose_simulation)
    target_compile_definitions(rangepose_bench PRIVATE
                               RANGEPOSE_BENCH_HAVE_SIMULATION)
  else()
    message(STATUS "rangepose_bench: no rangepose_simulation target, "
                   "BM_EstimateWithOdometry is left out")
  endif()
endif()
