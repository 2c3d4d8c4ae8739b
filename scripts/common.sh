# shellcheck shell=bash
# Shared settings for scripts/run_example.sh and scripts/run_tests.sh.
# Sourced, not run. Environment overrides:
#   BUILD_DIR   build directory (default: build, relative to the repo root)
#   BUILD_TYPE  CMAKE_BUILD_TYPE (default: Release)
#   JOBS        parallel build jobs (default: nproc)
#   RANGEPOSE_SKIP_DEPS=1  do not run scripts/install_deps.sh
#   CMAKE_ARGS  extra arguments for the configure step (word-split)

RANGEPOSE_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$RANGEPOSE_ROOT" || exit 1

BUILD_DIR="${BUILD_DIR:-build}"
BUILD_TYPE="${BUILD_TYPE:-Release}"
JOBS="${JOBS:-$(nproc 2>/dev/null || echo 2)}"

RANGEPOSE_T0="${RANGEPOSE_T0:-$(date +%s)}"
log() { echo "==> [$(($(date +%s) - RANGEPOSE_T0))s] $*"; }

install_deps() {
  log "installing dependencies"
  bash "$RANGEPOSE_ROOT/scripts/install_deps.sh"
}

# configure_build ARGS...: cmake -S . -B $BUILD_DIR with the build type and
# ARGS (e.g. -DRANGEPOSE_BUILD_TESTS=ON).
configure_build() {
  log "configuring $BUILD_DIR ($BUILD_TYPE)"
  # shellcheck disable=SC2086
  cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE="$BUILD_TYPE" "$@" \
    ${CMAKE_ARGS:-}
}

build_all() {
  log "building with $JOBS jobs"
  cmake --build "$BUILD_DIR" -j "$JOBS"
}
