#!/usr/bin/env bash
# Cross build for 64-bit ARM (aarch64) and its tests under qemu user
# emulation (docs/portability.md, "ARM").
#
#   bash scripts/run_arm_cross.sh          core + globalinit (no Ceres) and
#                                          their GoogleTest suites, run by
#                                          ctest under qemu-aarch64
#   bash scripts/run_arm_cross.sh --full   also the whole library and the CLI
#                                          against Debian's arm64 Ceres, run on
#                                          examples/data/two_robots.json
#
# Installs what it needs when run as root with apt-get (Debian 12):
# crossbuild-essential-arm64, qemu-user and, after dpkg --add-architecture
# arm64, libgtest-dev:arm64. --full unpacks Debian's arm64 Ceres, glog,
# gflags, SuiteSparse, ATLAS and zlib with apt-get download + dpkg -x into
# $ARM_SYSROOT (libceres-dev:arm64 cannot be installed next to the build
# machine's libceres-dev: the two conflict). When the toolchain cannot be
# had it says so and exits 0 (skipped).
# Environment:
#   ARM_BUILD_DIR         globalinit build (default build-arm64)
#   ARM_FULL_BUILD_DIR    --full build (default build-arm64-full)
#   ARM_SYSROOT           unpacked arm64 packages (default
#                         $ARM_BUILD_DIR-sysroot)
#   (logs of each step: $ARM_BUILD_DIR-logs/)
#   ARM_CTEST_REGEX       ctest -R filter (default: every test)
#   RANGEPOSE_TEST_SCALE  instance-count scale of the brute-force tests
#                         (default 0.2: qemu runs them ~10x slower)
#   JOBS                  build jobs (default nproc)
#   CMAKE_ARGS            extra configure arguments (word-split)
set -u -o pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT" || exit 1

FULL=0
[ "${1:-}" = "--full" ] && FULL=1
TRIPLE=aarch64-linux-gnu
TOOLCHAIN="$ROOT/cmake/toolchains/$TRIPLE.cmake"
BUILD="${ARM_BUILD_DIR:-build-arm64}"
FULL_BUILD="${ARM_FULL_BUILD_DIR:-build-arm64-full}"
case "$BUILD" in
  /*) base="$BUILD" ;;
  *) base="$ROOT/$BUILD" ;;
esac
SYSROOT="${ARM_SYSROOT:-$base-sysroot}"
JOBS="${JOBS:-$(nproc 2>/dev/null || echo 2)}"
LOGS="$base-logs"
mkdir -p "$LOGS"
export RANGEPOSE_TEST_SCALE="${RANGEPOSE_TEST_SCALE:-0.2}"
T0=$(date +%s)
log() { echo "==> arm64-cross [$(($(date +%s) - T0))s] $*"; }
skip() {
  echo "arm64-cross: SKIPPED: $*"
  exit 0
}
launcher=()
if command -v ccache >/dev/null 2>&1; then
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache
    -DCMAKE_C_COMPILER_LAUNCHER=ccache)
fi

SUDO=()
[ "$(id -u)" -ne 0 ] && command -v sudo >/dev/null 2>&1 && SUDO=(sudo -n)
can_install() {
  command -v apt-get >/dev/null 2>&1 &&
    { [ "$(id -u)" -eq 0 ] || [ "${#SUDO[@]}" -gt 0 ]; }
}
apt_install() {
  DEBIAN_FRONTEND=noninteractive "${SUDO[@]}" apt-get install -y -q \
    --no-remove "$@" >"$LOGS/apt.log" 2>&1
}

# 1. The cross compiler, qemu and GoogleTest for arm64.
gtest_config=/usr/lib/$TRIPLE/cmake/GTest/GTestConfig.cmake
if ! command -v $TRIPLE-g++ >/dev/null 2>&1 ||
  ! command -v qemu-aarch64 >/dev/null 2>&1 || [ ! -f $gtest_config ]; then
  can_install || skip "no $TRIPLE-g++, qemu-aarch64 or libgtest-dev:arm64, \
and apt-get cannot be run as root here (apt-get install \
crossbuild-essential-arm64 qemu-user; dpkg --add-architecture arm64; \
apt-get update; apt-get install libgtest-dev:arm64)"
  log "installing crossbuild-essential-arm64 qemu-user libgtest-dev:arm64"
  if ! dpkg --print-foreign-architectures | grep -qx arm64; then
    "${SUDO[@]}" dpkg --add-architecture arm64 ||
      skip "dpkg --add-architecture arm64 failed"
    "${SUDO[@]}" apt-get update -q >/dev/null 2>&1 ||
      skip "apt-get update failed after adding arm64"
  fi
  apt_install crossbuild-essential-arm64 qemu-user ||
    { "${SUDO[@]}" apt-get update -q >/dev/null 2>&1 &&
      apt_install crossbuild-essential-arm64 qemu-user; } ||
    skip "apt-get install crossbuild-essential-arm64 qemu-user failed \
(see $LOGS/apt.log)"
  apt_install libgtest-dev:arm64 ||
    skip "apt-get install libgtest-dev:arm64 failed (see $LOGS/apt.log)"
fi
log "$($TRIPLE-g++ --version | head -1); $(qemu-aarch64 --version | head -1)"

# 2. core + globalinit and their tests (RANGEPOSE_GLOBALINIT_ONLY).
log "configuring $BUILD"
# shellcheck disable=SC2086
cmake -S . -B "$BUILD" -DCMAKE_TOOLCHAIN_FILE="$TOOLCHAIN" \
  -DCMAKE_BUILD_TYPE=Release -DRANGEPOSE_GLOBALINIT_ONLY=ON "${launcher[@]}" \
  ${CMAKE_ARGS:-} >"$LOGS/configure.log" 2>&1 ||
  { cat "$LOGS/configure.log"; exit 1; }
log "building $BUILD with $JOBS jobs"
cmake --build "$BUILD" -j "$JOBS" >"$LOGS/build.log" 2>&1 ||
  { tail -50 "$LOGS/build.log"; exit 1; }
file "$BUILD/bin/sdwls_solver_test" | grep -q "ARM aarch64" ||
  { echo "arm64-cross: $BUILD/bin/sdwls_solver_test is not an aarch64 program"; exit 1; }
log "ctest under qemu-aarch64 (RANGEPOSE_TEST_SCALE=$RANGEPOSE_TEST_SCALE)"
(cd "$BUILD" && ctest -j "$JOBS" --output-on-failure \
  ${ARM_CTEST_REGEX:+-R "$ARM_CTEST_REGEX"}) || exit 1

[ "$FULL" -eq 1 ] || { log "done"; exit 0; }

# 3. --full: the whole library and the CLI against Debian's arm64 Ceres.
if [ ! -f "$SYSROOT/usr/lib/$TRIPLE/cmake/Ceres/CeresConfig.cmake" ]; then
  can_install || skip "--full needs apt-get to fetch the arm64 Ceres"
  log "unpacking the arm64 Ceres and its dependencies into $SYSROOT"
  debs="$SYSROOT-debs"
  mkdir -p "$debs" "$SYSROOT"
  # The packages apt would add for Ceres, less the C and C++ runtime that
  # the cross compiler brings (/usr/aarch64-linux-gnu; its headers must not
  # be shadowed), and zlib for the CLI.
  pkgs=$(apt-get install -s libceres-dev:arm64 libgflags-dev:arm64 \
    libgoogle-glog-dev:arm64 2>/dev/null |
    awk '/^Inst/ && $2 ~ /:arm64$/ {print $2}' |
    grep -vE '^(libc6|libgcc-s1|libstdc\+\+6|gcc-12-base):')
  [ -n "$pkgs" ] || skip "apt-get found no libceres-dev:arm64"
  pkgs="$pkgs zlib1g:arm64 zlib1g-dev:arm64"
  # shellcheck disable=SC2086
  (cd "$debs" && apt-get download $pkgs >"$debs/download.log" 2>&1) ||
    skip "apt-get download of the arm64 packages failed ($debs/download.log)"
  for d in "$debs"/*.deb; do dpkg -x "$d" "$SYSROOT"; done
  # What Debian's alternatives would link: BLAS and LAPACK from ATLAS.
  for l in libblas.so libblas.so.3 liblapack.so liblapack.so.3; do
    ln -sf "atlas/$l" "$SYSROOT/usr/lib/$TRIPLE/$l"
  done
  # Debian's CeresTargets.cmake names BLAS, LAPACK and ATLAS by absolute
  # /usr/lib/TRIPLE paths: point them into the folder.
  sed -i "s#/usr/lib/$TRIPLE/#$SYSROOT/usr/lib/$TRIPLE/#g" \
    "$SYSROOT/usr/lib/$TRIPLE/cmake/Ceres/CeresTargets.cmake"
fi
log "configuring $FULL_BUILD"
# shellcheck disable=SC2086
cmake -S . -B "$FULL_BUILD" -DCMAKE_TOOLCHAIN_FILE="$TOOLCHAIN" \
  -DRANGEPOSE_ARM64_SYSROOT="$SYSROOT" -DCMAKE_BUILD_TYPE=Release \
  -DRANGEPOSE_BUILD_TESTS=OFF -DRANGEPOSE_BUILD_BENCHMARKS=OFF \
  -DRANGEPOSE_BUILD_PYTHON=OFF "${launcher[@]}" ${CMAKE_ARGS:-} \
  >"$LOGS/full-configure.log" 2>&1 ||
  { cat "$LOGS/full-configure.log"; exit 1; }
log "building the CLI in $FULL_BUILD"
cmake --build "$FULL_BUILD" -j "$JOBS" --target rangepose_cli \
  >"$LOGS/full-build.log" 2>&1 || { tail -50 "$LOGS/full-build.log"; exit 1; }
lib="$SYSROOT/usr/lib/$TRIPLE"
out="$LOGS/two_robots.json"
log "rangepose --input=examples/data/two_robots.json under qemu-aarch64"
qemu-aarch64 -L /usr/$TRIPLE \
  -E LD_LIBRARY_PATH="$lib:$lib/atlas:$SYSROOT/lib/$TRIPLE" \
  "$FULL_BUILD/bin/rangepose" --input=examples/data/two_robots.json \
  >"$out" || { cat "$out"; exit 1; }
grep -q '"status": *"ok"' "$out" || { cat "$out"; exit 1; }
log "CLI on aarch64: status ok ($out)"
log "done"
