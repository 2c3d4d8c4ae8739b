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

# The statistical sweeps of scripts/sanitizer_release_only.txt ran in the
# Release ctest; here they are left out (every other test runs). A listed name
# that ctest does not know is an error, so the list cannot go stale silently.
release_only_regex() {
  local list="$RANGEPOSE_ROOT/scripts/sanitizer_release_only.txt" names=() n
  mapfile -t names < <(sed -e 's/#.*//' -e 's/[[:space:]]*$//' -e '/^$/d' "$list")
  local known
  known="$(cd "$build_abs" && ctest -N | sed -n 's/^ *Test *#[0-9]*: //p')"
  for n in "${names[@]}"; do
    if ! grep -qxF "$n" <<<"$known"; then
      echo "run_sanitized_tests: $list names '$n', which is not a ctest test;" \
        "rename or remove it there" >&2
      return 1
    fi
  done
  # ctest -E does not bring back a fixture's setup test: listing one would
  # fail the tests that need it.
  local setups
  setups="$(cd "$build_abs" && ctest --show-only=json-v1 | python3 -c '
import json, sys
for t in json.load(sys.stdin)["tests"]:
    if any(p["name"] == "FIXTURES_SETUP" for p in t.get("properties", [])):
        print(t["name"])')" || return 1
  for n in "${names[@]}"; do
    if grep -qxF "$n" <<<"$setups"; then
      echo "run_sanitized_tests: $list names '$n', a fixture other tests" \
        "need; remove it there" >&2
      return 1
    fi
  done
  local IFS='|'
  RELEASE_ONLY_REGEX="^(${names[*]//./\\.})\$"
  RELEASE_ONLY_COUNT=${#names[@]}
}
release_only_regex || exit 1

log "ctest under ASan + UBSan ($RELEASE_ONLY_COUNT Release-only sweeps left out)"
status=0
(cd "$build_abs" &&
  ctest --output-on-failure --no-tests=error --timeout 1800 -j "$JOBS" \
    -E "$RELEASE_ONLY_REGEX" "$@") ||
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
