# Cross build for 64-bit ARM Linux (aarch64) with Debian's cross compiler
# (apt-get install crossbuild-essential-arm64 qemu-user). Used by
# scripts/run_arm_cross.sh; docs/portability.md explains the steps.
#   cmake -S . -B build-arm64 \
#     -DCMAKE_TOOLCHAIN_FILE=cmake/toolchains/aarch64-linux-gnu.cmake \
#     -DRANGEPOSE_GLOBALINIT_ONLY=ON
# Libraries for the target come from Debian's multiarch packages
# (dpkg --add-architecture arm64; apt-get install libgtest-dev:arm64) in
# /usr/lib/aarch64-linux-gnu, or from a folder of unpacked arm64 packages
# given as RANGEPOSE_ARM64_SYSROOT (a prefix holding usr/lib/aarch64-linux-gnu
# and usr/include). Eigen and nlohmann_json are header-only: the build
# machine's copies serve.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(RANGEPOSE_CROSS_TRIPLE aarch64-linux-gnu)

set(CMAKE_C_COMPILER ${RANGEPOSE_CROSS_TRIPLE}-gcc)
set(CMAKE_CXX_COMPILER ${RANGEPOSE_CROSS_TRIPLE}-g++)

# Target libraries first; the build machine's /usr for header-only packages
# (Eigen3, nlohmann_json) and their CMake package files.
set(CMAKE_LIBRARY_ARCHITECTURE ${RANGEPOSE_CROSS_TRIPLE})
set(CMAKE_FIND_ROOT_PATH /usr/${RANGEPOSE_CROSS_TRIPLE} /)
if(DEFINED ENV{RANGEPOSE_ARM64_SYSROOT} AND NOT RANGEPOSE_ARM64_SYSROOT)
  set(RANGEPOSE_ARM64_SYSROOT $ENV{RANGEPOSE_ARM64_SYSROOT})
endif()
set(_rangepose_target_library_path "")
if(RANGEPOSE_ARM64_SYSROOT)
  list(PREPEND CMAKE_FIND_ROOT_PATH ${RANGEPOSE_ARM64_SYSROOT})
  # The unpacked libraries' own dependencies, at link and at run time (the
  # BLAS and LAPACK that Debian's alternatives would link in atlas/).
  set(_lib ${RANGEPOSE_ARM64_SYSROOT}/usr/lib/${RANGEPOSE_CROSS_TRIPLE})
  set(_dirs ${_lib} ${_lib}/atlas
      ${RANGEPOSE_ARM64_SYSROOT}/lib/${RANGEPOSE_CROSS_TRIPLE})
  string(REPLACE ";" ":" _rangepose_target_library_path "${_dirs}")
  foreach(_dir ${_dirs})
    foreach(_kind EXE SHARED MODULE)
      string(APPEND CMAKE_${_kind}_LINKER_FLAGS_INIT " -Wl,-rpath-link,${_dir}")
    endforeach()
  endforeach()
endif()
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)

# The tests (gtest_discover_tests at build time, ctest) run under qemu user
# emulation; -L names the target's C library and loader.
find_program(RANGEPOSE_QEMU_AARCH64 qemu-aarch64)
if(RANGEPOSE_QEMU_AARCH64)
  set(CMAKE_CROSSCOMPILING_EMULATOR
      ${RANGEPOSE_QEMU_AARCH64} -L /usr/${RANGEPOSE_CROSS_TRIPLE})
  if(_rangepose_target_library_path)
    list(APPEND CMAKE_CROSSCOMPILING_EMULATOR
         -E LD_LIBRARY_PATH=${_rangepose_target_library_path})
  endif()
endif()
