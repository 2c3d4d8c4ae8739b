# Helpers of the example programs (and of their tests), not installed. The
# two-robot simulator and the random instances they share with the tests and
# the benchmarks are in testing/ (rangepose::testing).

# rangepose_example_flags: the examples' command-line handling (gflags
# definitions, exit status 2 on a bad command line) and their shared output
# helpers (example_output.h).
add_library(rangepose_example_flags STATIC example_flags.cc example_output.cc)
target_include_directories(rangepose_example_flags PUBLIC
  ${CMAKE_CURRENT_SOURCE_DIR})
find_package(Threads REQUIRED)
target_link_libraries(rangepose_example_flags PUBLIC gflags Threads::Threads)
target_compile_features(rangepose_example_flags PUBLIC cxx_std_17)

# rangepose_mrclam: the UTIAS MRCLAM dataset reader (plain or gzip files).
find_package(ZLIB REQUIRED)
# rangepose_stream_window: a two-robot window through the stream API
# (stream_window.h), shared by the MRCLAM and UPF_RPE readers.
add_library(rangepose_stream_window STATIC stream_window.cc)
target_include_directories(rangepose_stream_window PUBLIC
  ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(rangepose_stream_window PUBLIC rangepose::solvers)
target_compile_features(rangepose_stream_window PUBLIC cxx_std_17)

add_library(rangepose_mrclam STATIC mrclam.cc)
target_include_directories(rangepose_mrclam PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(rangepose_mrclam PUBLIC rangepose::solvers
  PRIVATE rangepose_stream_window ZLIB::ZLIB nlohmann_json::nlohmann_json)
target_compile_features(rangepose_mrclam PUBLIC cxx_std_17)

# rangepose_upf_rpe: the reader of the UPF_RPE 10 Hz UWB + VIO CSVs.
add_library(rangepose_upf_rpe STATIC upf_rpe.cc)
target_include_directories(rangepose_upf_rpe PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(rangepose_upf_rpe PUBLIC rangepose::solvers
  PRIVATE rangepose_stream_window)
target_compile_features(rangepose_upf_rpe PUBLIC cxx_std_17)

# rangepose_truth_comparison: an estimate against the known truth, and the
# file helpers of the real-data examples.
add_library(rangepose_truth_comparison STATIC truth_comparison.cc)
target_include_directories(rangepose_truth_comparison PUBLIC
  ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(rangepose_truth_comparison PUBLIC rangepose::solvers)
target_compile_features(rangepose_truth_comparison PUBLIC cxx_std_17)
