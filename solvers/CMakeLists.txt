# solvers/: the estimation pipeline built on globalinit/ and cost_functions/.
add_library(rangepose_solvers STATIC src/estimator.cc src/chain_smoother.cc
  src/slam_factors.cc)
add_library(rangepose::solvers ALIAS rangepose_solvers)
set_target_properties(rangepose_solvers PROPERTIES EXPORT_NAME solvers)
target_include_directories(rangepose_solvers PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(rangepose_solvers PUBLIC rangepose::cost_functions
  rangepose::globalinit)
target_compile_features(rangepose_solvers PUBLIC cxx_std_17)
