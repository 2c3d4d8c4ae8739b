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

# examples/clean_rejection: the outlier stage on clean data (false
# rejections and how far they move the answer).
if(TARGET rangepose_testing)
  add_executable(clean_rejection ${CMAKE_CURRENT_LIST_DIR}/clean_rejection.cc)
  target_link_libraries(clean_rejection PRIVATE
    rangepose::testing rangepose::solvers rangepose_example_flags gflags)
endif()
