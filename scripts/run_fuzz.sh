#!/usr/bin/env bash
# Builds tests/fuzz/estimate_fuzzer (clang, -fsanitize=fuzzer,address,
# undefined) and fuzzes the CLI's JSON reader and the estimator for a bounded
# time, starting from a copy of tests/fuzz/corpus. Fails on any crash,
# timeout, leak, out-of-memory or sanitizer report; prints libFuzzer's final
# stats (number of executions) at the end.
#   bash scripts/run_fuzz.sh
# Environment (plus the build settings of scripts/sanitize_common.sh; the
# build directory is shared with scripts/run_sanitized_tests.sh):
#   FUZZ_SECONDS  total fuzzing time (default 60)
#   FUZZ_TIMEOUT  per-input timeout in seconds (default 10)
#   FUZZ_RSS_MB   memory limit in MB (default 2048)
#   FUZZ_MAX_LEN  largest generated input in bytes (default 8192)
#   FUZZ_ARGS     extra libFuzzer flags (word-split), e.g. -seed=1
# Crashing inputs are kept in $SANITIZE_BUILD_DIR/fuzz-artifacts/, the grown
# corpus in $SANITIZE_BUILD_DIR/fuzz-corpus/.
set -euo pipefail
# shellcheck source=scripts/sanitize_common.sh
source "$(dirname "${BASH_SOURCE[0]}")/sanitize_common.sh"

FUZZ_SECONDS="${FUZZ_SECONDS:-60}"
FUZZ_TIMEOUT="${FUZZ_TIMEOUT:-10}"
FUZZ_RSS_MB="${FUZZ_RSS_MB:-2048}"
FUZZ_MAX_LEN="${FUZZ_MAX_LEN:-8192}"

install_sanitize_deps
if ! sanitize_cxx_is_clang; then
  echo "run_fuzz: SANITIZE_CXX=$SANITIZE_CXX is not clang; libFuzzer needs" \
    "clang" >&2
  exit 1
fi
t0=$(date +%s)
configure_sanitize || { echo "run_fuzz: FAILED: configure" >&2; exit 1; }
log "building estimate_fuzzer with $JOBS jobs"
cmake --build "$BUILD_DIR" -j "$JOBS" --target estimate_fuzzer ||
  { echo "run_fuzz: FAILED: build" >&2; exit 1; }
t1=$(date +%s)

build_abs="$(cd "$BUILD_DIR" && pwd)"
fuzzer="$build_abs/bin/estimate_fuzzer"
[ -x "$fuzzer" ] || { echo "run_fuzz: $fuzzer was not built" >&2; exit 1; }
corpus="$build_abs/fuzz-corpus"
artifacts="$build_abs/fuzz-artifacts"
log_dir="$build_abs/fuzz-logs"
rm -rf "$corpus" "$log_dir"
mkdir -p "$artifacts"
cp -r tests/fuzz/corpus "$corpus"
mkdir -p "$log_dir"
# Reports on stderr: libFuzzer reads them from there.
sanitizer_env ""

log "fuzzing for ${FUZZ_SECONDS}s"
status=0
# shellcheck disable=SC2086
"$fuzzer" -max_total_time="$FUZZ_SECONDS" -timeout="$FUZZ_TIMEOUT" \
  -rss_limit_mb="$FUZZ_RSS_MB" -max_len="$FUZZ_MAX_LEN" \
  -dict=tests/fuzz/json.dict -artifact_prefix="$artifacts/" \
  -print_final_stats=1 ${FUZZ_ARGS:-} "$corpus" 2>"$log_dir/fuzz.log" ||
  status=$?
t2=$(date +%s)

# Belt and braces: a report that did not stop the run still fails it.
if grep -q -E 'ERROR: (AddressSanitizer|LeakSanitizer|UndefinedBehaviorSanitizer|libFuzzer)|runtime error:|^estimate_fuzzer: ' \
  "$log_dir/fuzz.log"; then
  [ "$status" -ne 0 ] || status=1
fi
if [ "$status" -ne 0 ]; then
  echo "run_fuzz: libFuzzer failed (exit $status); end of the log:" >&2
  tail -n 60 "$log_dir/fuzz.log" >&2
  echo "run_fuzz: reproducers in $artifacts:" >&2
  ls -l "$artifacts" >&2 || true
fi
grep -E '^(stat::|INFO: seed|#[0-9]+ +DONE)' "$log_dir/fuzz.log" || true
echo "run_fuzz: configure + build $((t1 - t0))s, fuzzing $((t2 - t1))s;" \
  "log $log_dir/fuzz.log"
if [ "$status" -ne 0 ]; then
  echo "run_fuzz: FAILED" >&2
  exit 1
fi
execs="$(sed -n 's/^stat::number_of_executed_units: *//p' "$log_dir/fuzz.log")"
echo "run_fuzz: no crash, timeout or leak in ${execs:-?} executions"
