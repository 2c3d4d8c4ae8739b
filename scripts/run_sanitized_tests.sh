#!/usr/bin/env bash
# Builds the library, tests, examples and the fuzzer with AddressSanitizer +
# UBSan (clang, -O1 -g1; no benchmarks) and runs the whole ctest suite under
# them. Fails on a failing test and on any sanitizer report, also one from a
# child process or from a test that expects a failure exit.
#   bash scripts/run_sanitized_tests.sh
# Settings (SANITIZE_BUILD_DIR, SANITIZE_CXX, JOBS, ...): see
# scripts/sanitize_common.sh. Extra arguments go to ctest (e.g. -R json_io).
set -euo pipefail
# shellcheck source=scripts/sanitize_common.sh
source "$(dirname "${BASH_SOURCE[0]}")/sanitize_common.sh"

install_sanitize_deps
t0=$(date +%s)
configure_sanitize || { echo "run_sanitized_tests: FAILED: configure" >&2; exit 1; }
build_all || { echo "run_sanitized_tests: FAILED: build" >&2; exit 1; }
t1=$(date +%s)
children_cpu
c1=$CHILDREN_CPU

build_abs="$(cd "$BUILD_DIR" && pwd)"
log_dir="$build_abs/sanitizer-logs"
rm -rf "$log_dir"
sanitizer_env "$log_dir"

log "ctest under ASan + UBSan"
status=0
(cd "$build_abs" &&
  ctest --output-on-failure --no-tests=error --timeout 1800 -j "$JOBS" "$@") ||
  status=1
t2=$(date +%s)
children_cpu
c2=$CHILDREN_CPU
check_sanitizer_reports "$log_dir" || status=1

echo "run_sanitized_tests: configure + build $((t1 - t0))s (CPU ${c1}s)," \
  "ctest $((t2 - t1))s (CPU $((c2 - c1))s)"
if [ "$status" -ne 0 ]; then
  echo "run_sanitized_tests: FAILED" >&2
  exit 1
fi
echo "run_sanitized_tests: all tests passed, no sanitizer reports"
