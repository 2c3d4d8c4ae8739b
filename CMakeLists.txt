cmake_minimum_required(VERSION 3.16)
project(rangepose VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Globally optimal range-based planar relative pose")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

# Build the top-level project's tests, examples and benchmarks by default; not
# when rangepose is pulled in with add_subdirectory.
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(_rangepose_top ON)
else()
  set(_rangepose_top OFF)
endif()
option(RANGEPOSE_BUILD_TESTS "Build the GoogleTest suite" ${_rangepose_top})
option(RANGEPOSE_BUILD_EXAMPLES "Build examples and the rangepose CLI" ${_rangepose_top})
option(RANGEPOSE_BUILD_BENCHMARKS "Build rangepose_bench" ${_rangepose_top})
# The SD-WLS kernel picks its AVX2 or baseline elimination at run time
# (RANGEPOSE_KERNEL_DISPATCH, globalinit/CMakeLists.txt): no option needs the
# build machine's CPU, and one binary runs on any x86-64 (and ARM) CPU.
option(RANGEPOSE_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
# Only rangepose::core and rangepose::globalinit (Eigen, no Ceres) and their
# tests: for a target with no Ceres, e.g. the aarch64 cross build
# (scripts/run_arm_cross.sh, cmake/toolchains/, docs/portability.md).
# Turns the examples, CLI, benchmarks and Python package off.
option(RANGEPOSE_GLOBALINIT_ONLY
       "Build only core and globalinit (no Ceres) and their tests" OFF)
if(RANGEPOSE_GLOBALINIT_ONLY)
  set(RANGEPOSE_BUILD_EXAMPLES OFF)
  set(RANGEPOSE_BUILD_BENCHMARKS OFF)
  set(RANGEPOSE_BUILD_PYTHON OFF)
endif()
# The Python package (python/): on by default in a top-level build when
# pybind11 and a Python 3 with its headers are found (Debian: python3-dev
# python3-pybind11 python3-numpy), except with RANGEPOSE_SANITIZE (an
# instrumented module cannot load into an uninstrumented python3). Debian's
# /usr/bin/python3 is preferred to another python3 on PATH.
set(_rangepose_python_default OFF)
if(_rangepose_top AND NOT RANGEPOSE_SANITIZE AND NOT RANGEPOSE_GLOBALINIT_ONLY)
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python3 COMPONENTS Interpreter Development.Module QUIET)
  if(Python3_FOUND)
    find_package(pybind11 2.6 CONFIG QUIET)
  endif()
  if(Python3_FOUND AND pybind11_FOUND)
    set(_rangepose_python_default ON)
  endif()
endif()
option(RANGEPOSE_BUILD_PYTHON "Build the Python package (pybind11)"
       ${_rangepose_python_default})

if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  add_compile_options(-Wall -Wextra)
  if(RANGEPOSE_SANITIZE)
    # Eigen switches to its own aligned malloc under AddressSanitizer; keep
    # the plain one so that Eigen code shared with Debian's (uninstrumented)
    # libceres.a allocates and frees alike.
    add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer
                        -fno-sanitize-recover=undefined
                        -DEIGEN_MALLOC_ALREADY_ALIGNED=1)
    add_link_options(-fsanitize=address,undefined)
  endif()
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)

include(GNUInstallDirs)

add_subdirectory(core)
add_subdirectory(globalinit)
set(_rangepose_libraries rangepose_core rangepose_globalinit)
set(_rangepose_header_dirs core/include/rangepose globalinit/include/rangepose)
set(RANGEPOSE_CONFIG_NEEDS_CERES OFF)
if(NOT RANGEPOSE_GLOBALINIT_ONLY)
  find_package(Ceres 2.0 REQUIRED)
  add_subdirectory(cost_functions)
  add_subdirectory(solvers)
  list(APPEND _rangepose_libraries rangepose_cost_functions rangepose_solvers)
  list(APPEND _rangepose_header_dirs cost_functions/include/rangepose
       solvers/include/rangepose)
  set(RANGEPOSE_CONFIG_NEEDS_CERES ON)
endif()

# rangepose::rangepose: the whole library (core and globalinit alone with
# RANGEPOSE_GLOBALINIT_ONLY).
add_library(rangepose INTERFACE)
add_library(rangepose::rangepose ALIAS rangepose)
target_link_libraries(rangepose INTERFACE ${_rangepose_libraries})
set(_rangepose_installed_targets rangepose ${_rangepose_libraries})

add_subdirectory(tools)

if((RANGEPOSE_BUILD_EXAMPLES OR RANGEPOSE_BUILD_TESTS) AND
   NOT RANGEPOSE_GLOBALINIT_ONLY)
  find_package(nlohmann_json 3 REQUIRED)
  find_package(gflags REQUIRED)
  add_subdirectory(cli)
endif()
# libFuzzer targets (tests/fuzz/, run by scripts/run_fuzz.sh): clang with
# RANGEPOSE_SANITIZE only. They instrument the library targets for coverage;
# the other executables still link them (the ASan runtime has the hooks).
option(RANGEPOSE_BUILD_FUZZERS "Build the libFuzzer targets (clang)" OFF)
if(RANGEPOSE_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "RANGEPOSE_BUILD_FUZZERS=ON needs clang (libFuzzer), "
      "but the C++ compiler is ${CMAKE_CXX_COMPILER_ID} "
      "(${CMAKE_CXX_COMPILER}); configure a fresh build directory with "
      "-DCMAKE_CXX_COMPILER=clang++")
  endif()
  if(RANGEPOSE_GLOBALINIT_ONLY)
    message(FATAL_ERROR "RANGEPOSE_BUILD_FUZZERS=ON needs the whole library "
      "(the fuzzers call the solvers); turn RANGEPOSE_GLOBALINIT_ONLY off")
  endif()
  if(NOT RANGEPOSE_SANITIZE)
    message(FATAL_ERROR "RANGEPOSE_BUILD_FUZZERS=ON needs "
      "-DRANGEPOSE_SANITIZE=ON (the fuzzers run under ASan and UBSan)")
  endif()
  if(NOT TARGET rangepose_cli_estimate)
    find_package(nlohmann_json 3 REQUIRED)
    find_package(gflags REQUIRED)
    add_subdirectory(cli)
  endif()
  add_subdirectory(tests/fuzz)
endif()
# rangepose::testing (testing/, not installed): the random instances and the
# two-robot simulator shared by the tests, the examples and the benchmarks,
# built whenever any of them is. examples/common: the examples' helpers (flags,
# output, dataset readers), also used by the tests.
if(RANGEPOSE_BUILD_EXAMPLES OR RANGEPOSE_BUILD_TESTS OR
   RANGEPOSE_BUILD_BENCHMARKS)
  add_subdirectory(testing)
endif()
if((RANGEPOSE_BUILD_EXAMPLES OR RANGEPOSE_BUILD_TESTS) AND
   NOT RANGEPOSE_GLOBALINIT_ONLY)
  add_subdirectory(examples/common)
endif()
if(RANGEPOSE_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(RANGEPOSE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
# With RANGEPOSE_SANITIZE the test programs' own code (brute-force
# references in Eigen-heavy loops) skips five UBSan checks that make it about
# 2x slower to compile and 5x slower to run; ASan still checks it, and the
# library, CLI and examples it runs keep every check.
if(RANGEPOSE_SANITIZE AND RANGEPOSE_BUILD_TESTS AND
   CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  function(_rangepose_lean_ubsan dir)
    get_property(targets DIRECTORY ${dir} PROPERTY BUILDSYSTEM_TARGETS)
    foreach(t ${targets})
      get_target_property(type ${t} TYPE)
      if(type STREQUAL "EXECUTABLE")
        target_compile_options(${t} PRIVATE
          -fno-sanitize=alignment,null,pointer-overflow,object-size,vptr)
      endif()
    endforeach()
    get_property(subdirs DIRECTORY ${dir} PROPERTY SUBDIRECTORIES)
    foreach(d ${subdirs})
      _rangepose_lean_ubsan(${d})
    endforeach()
  endfunction()
  _rangepose_lean_ubsan(${PROJECT_SOURCE_DIR}/tests)
endif()
if(RANGEPOSE_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
if(RANGEPOSE_BUILD_PYTHON)
  if(NOT pybind11_FOUND)
    if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
      set(Python3_EXECUTABLE /usr/bin/python3)
    endif()
    find_package(Python3 COMPONENTS Interpreter Development.Module REQUIRED)
    find_package(pybind11 2.6 CONFIG REQUIRED)
  endif()
  if(NOT TARGET rangepose_cli_estimate)
    find_package(nlohmann_json 3 REQUIRED)
    find_package(gflags REQUIRED)
    add_subdirectory(cli)
  endif()
  add_subdirectory(python)
endif()

# Install and package config: find_package(rangepose CONFIG REQUIRED).
install(TARGETS ${_rangepose_installed_targets}
        EXPORT rangeposeTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
foreach(dir ${_rangepose_header_dirs})
  install(DIRECTORY ${dir} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
          FILES_MATCHING PATTERN "*.h")
endforeach()
set(RANGEPOSE_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/rangepose)
install(EXPORT rangeposeTargets NAMESPACE rangepose::
        DESTINATION ${RANGEPOSE_CMAKE_DIR})
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/rangeposeConfig.cmake.in
  ${PROJECT_BINARY_DIR}/rangeposeConfig.cmake
  INSTALL_DESTINATION ${RANGEPOSE_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/rangeposeConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES ${PROJECT_BINARY_DIR}/rangeposeConfig.cmake
              ${PROJECT_BINARY_DIR}/rangeposeConfigVersion.cmake
        DESTINATION ${RANGEPOSE_CMAKE_DIR})
