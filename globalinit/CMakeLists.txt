# globalinit/: closed-form and polynomial initializers. No Ceres dependency.
add_library(rangepose_globalinit
  src/squared_distance_model.cc
  src/sdwls_solver.cc
  src/sdwls_profile.cc
  src/linear_five_distance.cc
  src/odometry.cc
  src/squared_residual_covariance.cc
  src/three_range_solver.cc
  src/outlier_rejection.cc
)
add_library(rangepose::globalinit ALIAS rangepose_globalinit)
set_target_properties(rangepose_globalinit PROPERTIES EXPORT_NAME globalinit)
target_include_directories(rangepose_globalinit PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(rangepose_globalinit PUBLIC rangepose::core)
target_compile_features(rangepose_globalinit PUBLIC cxx_std_17)
# The SD-WLS kernel is its own object library (the fuzz build instruments it
# by name). Plain Eigen, default flags; its elimination loop is compiled for
# AVX2 and baseline and picked at run time (RANGEPOSE_KERNEL_DISPATCH).
add_library(rangepose_sdwls_kernel OBJECT src/sdwls_kernel.cc)
target_link_libraries(rangepose_sdwls_kernel PRIVATE Eigen3::Eigen)
target_compile_features(rangepose_sdwls_kernel PRIVATE cxx_std_17)
target_sources(rangepose_globalinit PRIVATE
  $<TARGET_OBJECTS:rangepose_sdwls_kernel>)
# Run-time dispatch of the template elimination (GCC, x86-64): compiled for
# Haswell (AVX2, FMA) and for the baseline, chosen by the CPU at load time
# (an ifunc). OFF builds the baseline only (the CI's portable check).
option(RANGEPOSE_KERNEL_DISPATCH
       "Compile the SD-WLS elimination for AVX2 and baseline, picked at run time"
       ON)
# On other processors (aarch64: cmake/toolchains/, docs/portability.md) and
# compilers the option has no effect: sdwls_kernel.cc compiles the baseline
# alone (its preprocessor guard).
if(RANGEPOSE_KERNEL_DISPATCH)
  target_compile_definitions(rangepose_sdwls_kernel
                             PRIVATE RANGEPOSE_KERNEL_DISPATCH)
  if(NOT CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$" OR
     NOT CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    message(STATUS "rangepose: SD-WLS kernel dispatch needs GCC on x86-64; "
      "${CMAKE_CXX_COMPILER_ID} on ${CMAKE_SYSTEM_PROCESSOR} builds the "
      "baseline elimination only")
  endif()
endif()
