# cost_functions/: Ceres residuals and the pose manifold used to refine the
# SD-WLS estimate (i-WLS on ranges, maximum likelihood with odometry).
add_library(rangepose_cost_functions STATIC
  src/correlated_range_residual.cc
  src/odometry_residual.cc
  src/pose2_manifold.cc
  src/range_residual.cc
  src/team_range_residual.cc
)
add_library(rangepose::cost_functions ALIAS rangepose_cost_functions)
set_target_properties(rangepose_cost_functions PROPERTIES
  EXPORT_NAME cost_functions)
target_include_directories(rangepose_cost_functions PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(rangepose_cost_functions PUBLIC
  rangepose::core Ceres::ceres)
target_compile_features(rangepose_cost_functions PUBLIC cxx_std_17)
