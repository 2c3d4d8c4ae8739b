# solvers/: the estimation pipeline built on globalinit/ and cost_functions/.
# The pipeline of Estimate(), one file per stage (docs/architecture.md).
add_library(rangepose_solvers STATIC
  src/chain_smoother.cc
  src/diagnosis.cc
  src/estimator.cc
  src/estimator_options.cc
  src/heading_grid.cc
  src/online_estimator.cc
  src/online_replay.cc
  src/online_warm.cc
  src/online_window.cc
  src/initialization.cc
  src/input_checks.cc
  src/outlier_stage.cc
  src/range_noise.cc
  src/readmission.cc
  src/refinement.cc
  src/refinement_problem.cc
  src/slam_factors.cc
  src/start_selection.cc
  src/team_estimator.cc
  src/team_joint.cc
  src/team_multilateration.cc
  src/team_pair_covariance.cc
  src/team_pairwise.cc
  src/stream.cc
  src/stream_checks.cc
  src/team_synchronization.cc
  src/uncertainty.cc
)
add_library(rangepose::solvers ALIAS rangepose_solvers)
set_target_properties(rangepose_solvers PROPERTIES EXPORT_NAME solvers)
target_include_directories(rangepose_solvers PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(rangepose_solvers PUBLIC rangepose::cost_functions
  rangepose::globalinit)
target_compile_features(rangepose_solvers PUBLIC cxx_std_17)
