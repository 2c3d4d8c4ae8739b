# Tests of the MRCLAM reader (examples/common/mrclam.{h,cc}) and of
# examples/mrclam. Included from tests/examples/CMakeLists.txt. The dataset is
# not in this repository: the data-based tests skip (GTEST_SKIP) when
# DATA_DIR/scenarios is absent. DATA_DIR is the environment variable
# RANGEPOSE_DATA_DIR, else ../shared/data/real beside the repository, the
# default location of a local copy of the dataset.
get_filename_component(_rangepose_mrclam_data
  ${CMAKE_CURRENT_LIST_DIR}/../../../shared/data/real ABSOLUTE)
find_package(ZLIB REQUIRED)  # the test reads the gzip files itself
if(TARGET rangepose_mrclam)
  rangepose_add_gtest(${CMAKE_CURRENT_LIST_DIR}/mrclam_test.cc rangepose_mrclam
    ZLIB::ZLIB)
  target_compile_definitions(mrclam_test PRIVATE
    RANGEPOSE_DEFAULT_DATA_DIR="${_rangepose_mrclam_data}")
endif()
if(TARGET mrclam)
  # The default window (dataset 6, robots 3 and 4, 30 s) with a truth check,
  # when the data are there (exit status 77 = skipped otherwise).
  add_test(NAME example_mrclam COMMAND mrclam --check)
  set_tests_properties(example_mrclam PROPERTIES SKIP_RETURN_CODE 77)
  add_test(NAME example_mrclam_help COMMAND mrclam --help)
  set_tests_properties(example_mrclam_help PROPERTIES
    PASS_REGULAR_EXPRESSION "--scenarios")
  add_test(NAME example_mrclam_bad_flag COMMAND mrclam --window=-1)
  set_tests_properties(example_mrclam_bad_flag PROPERTIES WILL_FAIL TRUE)
endif()
