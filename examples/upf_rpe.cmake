# examples/upf_rpe: relative pose of the two UPF_RPE TurtleBots from their UWB
# ranges and VIO odometry, against the Vicon truth. The dataset is not in this
# repository; the program reads DATA_DIR/upf_rpe/*_10hz.csv (see below).
# Included from examples/CMakeLists.txt. rangepose_upf_rpe is the reader
# (examples/common/upf_rpe.{h,cc}).
if(TARGET rangepose_upf_rpe)
  add_executable(upf_rpe ${CMAKE_CURRENT_LIST_DIR}/upf_rpe.cc)
  target_link_libraries(upf_rpe PRIVATE rangepose_upf_rpe
    rangepose_example_flags rangepose_truth_comparison gflags)
  # Default DATA_DIR, the default location of a local copy of the dataset:
  # ../shared/data/real beside the repository (overridden by --data_dir or the
  # environment variable RANGEPOSE_DATA_DIR).
  get_filename_component(_rangepose_upf_default_data_dir
    ${CMAKE_CURRENT_LIST_DIR}/../../shared/data/real ABSOLUTE)
  target_compile_definitions(upf_rpe PRIVATE
    RANGEPOSE_DEFAULT_DATA_DIR="${_rangepose_upf_default_data_dir}")
endif()
