# examples/mrclam: relative pose of two MRCLAM robots from their ranges and
# odometry, against the Vicon truth. The dataset is not in this repository;
# the program reads DATA_DIR/mrclam/ and DATA_DIR/scenarios/ (see below).
# Included from examples/CMakeLists.txt. rangepose_mrclam is the reader
# (examples/common/mrclam.{h,cc}).
if(TARGET rangepose_mrclam)
  add_executable(mrclam ${CMAKE_CURRENT_LIST_DIR}/mrclam.cc)
  target_link_libraries(mrclam PRIVATE rangepose_mrclam rangepose_example_flags
    rangepose_truth_comparison rangepose_stream_window
    gflags)
  # Default DATA_DIR, the default location of a local copy of the dataset:
  # ../shared/data/real beside the repository (overridden by --data_dir or the
  # environment variable RANGEPOSE_DATA_DIR).
  get_filename_component(_rangepose_default_data_dir
    ${CMAKE_CURRENT_LIST_DIR}/../../shared/data/real ABSOLUTE)
  get_filename_component(_rangepose_repo_dir ${CMAKE_CURRENT_LIST_DIR}/..
    ABSOLUTE)
  target_compile_definitions(mrclam PRIVATE
    RANGEPOSE_DEFAULT_DATA_DIR="${_rangepose_default_data_dir}"
    RANGEPOSE_REPO_DIR="${_rangepose_repo_dir}")
endif()
