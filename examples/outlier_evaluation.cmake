# examples/outlier_evaluation: the outlier rejection stage (issue 5) in the
# seed paper's simulation setting with NLOS ranges. Included from
# examples/CMakeLists.txt; paths are taken from this file's directory. The
# instances come from the tests' generators (tests/globalinit/
# test_instances.h, outlier_instances.h, header-only).
if(TARGET rangepose_solvers)
  add_executable(outlier_evaluation
    ${CMAKE_CURRENT_LIST_DIR}/outlier_evaluation.cc)
  target_include_directories(outlier_evaluation PRIVATE
    ${PROJECT_SOURCE_DIR}/tests/globalinit)
  target_link_libraries(outlier_evaluation PRIVATE
    rangepose::solvers rangepose_example_flags gflags)
endif()
