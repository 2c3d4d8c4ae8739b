# Runnable example programs (the rangepose CLI itself lives in cli/). They
# land in build/bin.

# rangepose_simulation, the two-robot simulator (examples/common). The tests
# and benchmarks link it too, so the top-level CMakeLists.txt may have added
# it already (also when the examples are off).
if(TARGET rangepose_solvers AND NOT TARGET rangepose_simulation)
  add_subdirectory(common)
endif()

if(TARGET rangepose_simulation)
  # A user's own ceres::Problem with two pose chains, rangepose's SD-WLS seed
  # and range factors, and the relative pose's marginal covariance.
  add_executable(embed_in_slam_backend embed_in_slam_backend.cc)
  target_link_libraries(embed_in_slam_backend PRIVATE
    rangepose_simulation rangepose_example_flags rangepose::solvers gflags)
endif()
include(${CMAKE_CURRENT_SOURCE_DIR}/monte_carlo.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/mrclam.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/upf_rpe.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/two_robot_experiment.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/outlier_evaluation.cmake)
