# examples/outlier_evaluation: the outlier rejection stage in the seed
# paper's simulation setting with NLOS ranges. Included from
# examples/CMakeLists.txt; paths are taken from this file's directory. The
# instances come from the generators shared with the tests
# (rangepose/testing/instances.h, outlier_instances.h, rangepose::testing).
if(TARGET rangepose_testing)
  add_executable(outlier_evaluation
    ${CMAKE_CURRENT_LIST_DIR}/outlier_evaluation.cc)
  target_link_libraries(outlier_evaluation PRIVATE
    rangepose::testing rangepose::solvers rangepose_example_flags gflags)
endif()
