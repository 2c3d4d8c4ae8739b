# shellcheck shell=bash
# Shared settings for scripts/run_sanitized_tests.sh and scripts/run_fuzz.sh.
# Sourced, not run. Both use ONE build directory with one configuration
# (clang, ASan + UBSan, -O1 -g1, tests, examples and the fuzzer; no
# benchmarks), so running both builds the code once. The test programs' own
# code skips five costly UBSan checks (see the top-level CMakeLists.txt).
# Environment overrides:
#   SANITIZE_BUILD_DIR  build directory (default: build-sanitize)
#   SANITIZE_CXX        C++ compiler (default: clang++; the fuzzer needs clang)
#   SANITIZE_FLAGS      optimisation and debug flags (default: -O1 -g1)
#   RANGEPOSE_TEST_SCALE  instance-count scale of the brute-force tests
#                         (default here: 0.2; see sanitizer_env)
#   JOBS, CMAKE_ARGS, RANGEPOSE_SKIP_DEPS: see scripts/common.sh.

BUILD_DIR="${SANITIZE_BUILD_DIR:-build-sanitize}"
# Debug (no NDEBUG: Eigen's bounds and size assertions stay on), with the
# optimisation level set by SANITIZE_FLAGS.
BUILD_TYPE=Debug
# shellcheck source=scripts/common.sh
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

SANITIZE_CXX="${SANITIZE_CXX:-clang++}"
SANITIZE_FLAGS="${SANITIZE_FLAGS:--O1 -g1}"

# install_deps plus clang, its sanitizer and libFuzzer runtimes and
# llvm-symbolizer (for symbolized reports).
install_sanitize_deps() {
  install_deps
  bash "$RANGEPOSE_ROOT/scripts/install_deps.sh" clang libclang-rt-14-dev llvm
}

sanitize_cxx_is_clang() {
  case "$("$SANITIZE_CXX" --version 2>/dev/null | head -n 1)" in
    *clang*) return 0 ;;
    *) return 1 ;;
  esac
}

configure_sanitize() {
  local fuzzers=ON
  if ! sanitize_cxx_is_clang; then
    echo "sanitize: $SANITIZE_CXX is not clang: no fuzzer" >&2
    fuzzers=OFF
  fi
  configure_build -DCMAKE_CXX_COMPILER="$SANITIZE_CXX" \
    -DCMAKE_CXX_FLAGS_DEBUG="$SANITIZE_FLAGS" \
    -DRANGEPOSE_SANITIZE=ON -DRANGEPOSE_BUILD_FUZZERS="$fuzzers" \
    -DRANGEPOSE_BUILD_TESTS=ON -DRANGEPOSE_BUILD_EXAMPLES=ON \
    -DRANGEPOSE_BUILD_BENCHMARKS=OFF
}

# Runtime options. With a directory $1, reports go to files there (one per
# process), so that a report from a child process (the CLI tests run
# bin/rangepose with its stderr redirected) or from a test expected to fail
# is still seen; without, to stderr.
sanitizer_env() {
  local common="print_stacktrace=1"
  if [ -n "${1:-}" ]; then
    mkdir -p "$1"
    common="$common:log_path=$1/report"
  fi
  export ASAN_OPTIONS="$common:halt_on_error=1:detect_leaks=1:strict_string_checks=1:check_initialization_order=1:detect_stack_use_after_return=1"
  export UBSAN_OPTIONS="$common:halt_on_error=1"
  # The instrumented build runs the brute-force references 30-60x slower:
  # their tests use a fifth of their instances (rangepose/testing/
  # instances.h, ScaledTrialCount). Every test still runs.
  export RANGEPOSE_TEST_SCALE="${RANGEPOSE_TEST_SCALE:-0.2}"
  # No leak suppressions are needed: nothing in Debian's uninstrumented
  # libceres.a, glog or gflags leaks in the suite.
  export LSAN_OPTIONS="$common"
  if command -v llvm-symbolizer >/dev/null 2>&1; then
    export ASAN_SYMBOLIZER_PATH
    ASAN_SYMBOLIZER_PATH="$(command -v llvm-symbolizer)"
  fi
}

# Sets CHILDREN_CPU to the CPU seconds (user + sys) used so far by the
# script's child processes. Call it directly, not in $(...): `times` must run
# in this shell.
children_cpu() {
  local f
  f="$(mktemp)"
  times >"$f"
  # shellcheck disable=SC2034  # read by the caller
  CHILDREN_CPU="$(awk 'NR == 2 {
    s = 0
    for (i = 1; i <= NF; i++) { split($i, a, /[ms]/); s += 60 * a[1] + a[2] }
    printf "%d", s }' "$f")"
  rm -f "$f"
}

# Prints the summary of every report under $1; fails if there is one.
check_sanitizer_reports() {
  local log_dir="$1" reports=()
  mapfile -t reports < <(find "$log_dir" -type f -name 'report*' | LC_ALL=C sort)
  if [ ${#reports[@]} -eq 0 ]; then
    echo "sanitize: no sanitizer reports"
    return 0
  fi
  echo "sanitize: ${#reports[@]} sanitizer report(s) in $log_dir:" >&2
  local f
  for f in "${reports[@]}"; do
    echo "--- $f" >&2
    grep -m 1 -E 'ERROR: |runtime error:' "$f" >&2 || head -n 3 "$f" >&2
    grep -m 8 -E '^ *#[0-9]+ ' "$f" >&2 || true
    grep -m 1 '^SUMMARY:' "$f" >&2 || true
  done
  return 1
}
