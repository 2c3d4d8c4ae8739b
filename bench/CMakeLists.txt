# rangepose_bench: Google Benchmark timings of the global initializers.
#   rangepose_bench --benchmark_filter=BM_SdWlsSolve/
add_executable(rangepose_bench globalinit_bench.cc)
target_link_libraries(rangepose_bench PRIVATE rangepose::globalinit
                      benchmark::benchmark)
# Shares the random instance generator with the tests.
target_include_directories(rangepose_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests)
