# rangepose_testing (rangepose::testing): test support shared by the tests,
# the examples and the benchmarks. Not installed and not exported; the
# top-level CMakeLists.txt adds it whenever any of them is built.
#   target_link_libraries(my_target PRIVATE rangepose::testing)
# Headers (include/rangepose/testing/):
#   rangepose/testing/instances.h          seeded random instances with ground
#                                          truth (namespace rangepose::testing)
#   rangepose/testing/outlier_instances.h  NLOS outliers on top of them
#   rangepose/testing/two_robot_simulation.h
#                                          the two-robot wheel-odometry and
#                                          range simulator (rangepose::sim)
#   rangepose/testing/team_simulation.h    its M-robot version (rangepose::sim)
#   rangepose/testing/stream_simulation.h  M robots' raw logs: 50 Hz odometry,
#                                          10 Hz ranges, antennas, range bias
# With RANGEPOSE_GLOBALINIT_ONLY only the header-only instances (instances.h,
# outlier_instances.h; the simulators need the solvers).
if(RANGEPOSE_GLOBALINIT_ONLY)
  add_library(rangepose_testing INTERFACE)
  add_library(rangepose::testing ALIAS rangepose_testing)
  target_include_directories(rangepose_testing INTERFACE
    ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(rangepose_testing INTERFACE rangepose::core)
  target_compile_features(rangepose_testing INTERFACE cxx_std_17)
  return()
endif()
add_library(rangepose_testing STATIC src/stream_simulation.cc src/team_simulation.cc
  src/two_robot_simulation.cc)
add_library(rangepose::testing ALIAS rangepose_testing)
target_include_directories(rangepose_testing PUBLIC
  ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rangepose_testing PUBLIC rangepose::core
  rangepose::solvers PRIVATE rangepose::globalinit)
target_compile_features(rangepose_testing PUBLIC cxx_std_17)
