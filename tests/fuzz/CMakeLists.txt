# estimate_fuzzer: libFuzzer over the CLI's JSON reader and the estimator
# (estimate_fuzzer.cc). Added by the top-level CMakeLists.txt when
# RANGEPOSE_BUILD_FUZZERS=ON (clang, RANGEPOSE_SANITIZE=ON); run it with
# scripts/run_fuzz.sh.

# Coverage feedback from the code under test. Only these targets are
# instrumented; the tests and examples that link them get the ASan runtime's
# no-op coverage hooks.
foreach(t rangepose_globalinit rangepose_sdwls_kernel rangepose_cost_functions
          rangepose_solvers rangepose_json_io rangepose_cli_estimate)
  target_compile_options(${t} PRIVATE -fsanitize=fuzzer-no-link)
endforeach()

add_executable(estimate_fuzzer estimate_fuzzer.cc)
target_link_libraries(estimate_fuzzer PRIVATE rangepose_cli_estimate
                      nlohmann_json::nlohmann_json)
target_compile_options(estimate_fuzzer PRIVATE -fsanitize=fuzzer)
target_link_options(estimate_fuzzer PRIVATE -fsanitize=fuzzer)

# With the tests: every seed input once, no fuzzing (a crash fails the test).
if(RANGEPOSE_BUILD_TESTS)
  enable_testing()
  add_test(NAME fuzz_estimate_corpus
           COMMAND estimate_fuzzer -runs=0 -timeout=60
                   ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
endif()
