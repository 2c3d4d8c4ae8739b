# core/: the base every layer builds on: types, Status, input validation, the
# angle convention, the range model, chi-square quantiles and number
# formatting. Depends on Eigen only.
add_library(rangepose_core
  src/angle.cc
  src/format.cc
  src/statistics.cc
  src/status.cc
  src/types.cc
  src/validation.cc
)
add_library(rangepose::core ALIAS rangepose_core)
set_target_properties(rangepose_core PROPERTIES EXPORT_NAME core)
target_include_directories(rangepose_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(rangepose_core PUBLIC Eigen3::Eigen)
target_compile_features(rangepose_core PUBLIC cxx_std_17)
