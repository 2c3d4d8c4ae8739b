# Tests of the UPF_RPE reader (examples/common/upf_rpe.{h,cc}) and of
# examples/upf_rpe. Included from tests/examples/CMakeLists.txt. The dataset
# is not in this repository: the data-based tests skip (GTEST_SKIP) when
# DATA_DIR/upf_rpe is absent. DATA_DIR is the environment variable
# RANGEPOSE_DATA_DIR, else ../shared/data/real beside the repository, the
# default location of a local copy of the dataset.
get_filename_component(_rangepose_upf_rpe_data
  ${CMAKE_CURRENT_LIST_DIR}/../../../shared/data/real ABSOLUTE)
if(TARGET rangepose_upf_rpe)
  rangepose_add_gtest(${CMAKE_CURRENT_LIST_DIR}/upf_rpe_test.cc
    rangepose_upf_rpe)
  target_compile_definitions(upf_rpe_test PRIVATE
    RANGEPOSE_DEFAULT_DATA_DIR="${_rangepose_upf_rpe_data}")
endif()
if(TARGET upf_rpe)
  # The default window (exp4, 30 s from 145 s at 1 Hz) with a truth check,
  # when the data are there (exit status 77 = skipped otherwise).
  add_test(NAME example_upf_rpe COMMAND upf_rpe --check)
  set_tests_properties(example_upf_rpe PROPERTIES SKIP_RETURN_CODE 77)
  add_test(NAME example_upf_rpe_help COMMAND upf_rpe --help)
  set_tests_properties(example_upf_rpe_help PROPERTIES
    PASS_REGULAR_EXPRESSION "--sweep_window")
  add_test(NAME example_upf_rpe_bad_flag COMMAND upf_rpe --rate=3)
  set_tests_properties(example_upf_rpe_bad_flag PROPERTIES WILL_FAIL TRUE)
  add_test(NAME example_upf_rpe_unknown_flag COMMAND upf_rpe --no_such_flag)
  set_tests_properties(example_upf_rpe_unknown_flag PROPERTIES WILL_FAIL TRUE)
endif()
