#!/usr/bin/env bash
# Installs the dependencies, builds everything (library, tests, examples,
# benchmarks; Release) and runs every check:
#   1. ctest (the GoogleTest suites and the CLI tests),
#   2. install to a temporary prefix, then build and run tests/consumer against
#      it (find_package(rangepose CONFIG REQUIRED)),
#   3. build/bin/rangepose on examples/data/two_robots.json (must succeed),
#      and the installed Python package (python/) on it,
#   4. build/bin/rangepose_bench once with a tiny minimum time,
#   5. clang-format --dry-run -Werror on every *.h and *.cc,
#   5b. the portable SD-WLS kernel, under `qemu-x86_64 -cpu Westmere` (a CPU
#      without AVX2; scripts/install_deps.sh installs qemu-user, the stage
#      runs natively when it is missing): the default build's SD-WLS tests
#      and the CLI on the bundled example (one binary, kernel picked at run
#      time), then the kernel built with -DRANGEPOSE_KERNEL_DISPATCH=OFF
#      (baseline x86-64 code only, no AVX2 clone) in its own build directory;
#      without qemu, that build's SD-WLS tests run natively instead,
#   6. with RANGEPOSE_SANITIZERS=1 (as .ci/run does), after those:
#      scripts/run_sanitized_tests.sh (ctest under ASan + UBSan, its own
#      build directory) and scripts/run_fuzz.sh (FUZZ_SECONDS, default 60).
# Every check runs even when an earlier one fails; exits nonzero if any failed.
#   bash scripts/run_tests.sh
# Settings (BUILD_DIR, BUILD_TYPE, JOBS, ...): see scripts/common.sh.
set -euo pipefail
# shellcheck source=scripts/common.sh
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

start_time=$(date +%s)

install_deps

bench=ON
if [ ! -f bench/CMakeLists.txt ]; then
  echo "run_tests: warning: bench/CMakeLists.txt missing; benchmarks disabled"
  bench=OFF
fi
configure_build -DRANGEPOSE_BUILD_TESTS=ON -DRANGEPOSE_BUILD_EXAMPLES=ON \
  -DRANGEPOSE_BUILD_BENCHMARKS="$bench" ||
  { echo "run_tests: FAILED: configure" >&2; exit 1; }
build_all || { echo "run_tests: FAILED: build" >&2; exit 1; }

build_abs="$(cd "$BUILD_DIR" && pwd)"
work="$(mktemp -d "${TMPDIR:-/tmp}/rangepose-tests.XXXXXX")"
trap 'rm -rf "$work"' EXIT

failed=()
passed=()
# stage NAME COMMAND...: runs COMMAND, records NAME as passed or failed.
stage() {
  local name="$1"
  shift
  log "check: $name"
  if "$@"; then
    passed+=("$name")
  else
    echo "run_tests: FAILED: $name" >&2
    failed+=("$name")
  fi
}

run_ctest() {
  (cd "$build_abs" &&
    ctest --output-on-failure --no-tests=error --timeout 600 -j "$JOBS")
}

run_consumer() {
  local prefix="$work/prefix" consumer_build="$work/consumer-build"
  cmake --install "$build_abs" --prefix "$prefix" >"$work/install.log" ||
    { cat "$work/install.log"; return 1; }
  cmake -S tests/consumer -B "$consumer_build" \
    -DCMAKE_BUILD_TYPE="$BUILD_TYPE" -DCMAKE_PREFIX_PATH="$prefix" \
    -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF || return 1
  # The package must come from the fresh install, not from elsewhere.
  local found
  found="$(sed -n 's/^rangepose_DIR:PATH=//p' "$consumer_build/CMakeCache.txt")"
  case "$found" in
    "$prefix"/*) echo "consumer: rangepose_DIR=$found" ;;
    *)
      echo "consumer: found rangepose in '$found', not under $prefix" >&2
      return 1
      ;;
  esac
  cmake --build "$consumer_build" -j "$JOBS" || return 1
  "$consumer_build/rangepose_consumer" || return 1
  "$consumer_build/embed_in_slam_backend" --check --init=estimate
}

# The README's first command: the CLI on the bundled example must succeed.
run_example() {
  local cli="$build_abs/bin/rangepose"
  if [ ! -x "$cli" ]; then
    echo "run_tests: $cli was not built" >&2
    return 1
  fi
  "$cli" --input="$example" >"$work/example.json" || {
    echo "run_tests: rangepose exited with status $? on $example" >&2
    cat "$work/example.json"
    return 1
  }
  grep -q '"status": *"ok"' "$work/example.json" || {
    echo "run_tests: rangepose printed no \"status\": \"ok\":" >&2
    cat "$work/example.json"
    return 1
  }
  cat "$work/example.json"
}

# The Python package as installed: imported from the install prefix by the
# python3 it was built for, it must solve the bundled example.
run_python_install() {
  local cache="$build_abs/CMakeCache.txt" prefix="$work/python-prefix"
  if ! grep -q '^RANGEPOSE_BUILD_PYTHON:BOOL=ON' "$cache"; then
    echo "run_tests: the Python package was not built (RANGEPOSE_BUILD_PYTHON" \
      "is off: are python3-dev and python3-pybind11 installed?)" >&2
    return 1
  fi
  local python dir
  python="$(sed -n 's/^_Python3_EXECUTABLE:INTERNAL=//p' "$cache")"
  dir="$(sed -n 's/^RANGEPOSE_PYTHON_INSTALL_DIR:STRING=//p' "$cache")"
  cmake --install "$build_abs" --prefix "$prefix" >"$work/python-install.log" ||
    { cat "$work/python-install.log"; return 1; }
  (cd "$work" && PYTHONPATH="$prefix/$dir" "$python" - "$RANGEPOSE_ROOT/$example" "$prefix" <<'PY'
import json, sys
import rangepose
assert rangepose.__file__.startswith(sys.argv[2]), rangepose.__file__
with open(sys.argv[1]) as f:
    out = rangepose.estimate_json(json.load(f))
assert out["status"] == "ok", out
print("python: installed package", rangepose.__file__, "pose", out["pose"])
PY
  )
}

run_bench() {
  local bin="$build_abs/bin/rangepose_bench"
  if [ ! -x "$bin" ]; then
    echo "run_tests: benchmarks enabled but $bin was not built" >&2
    return 1
  fi
  "$bin" --benchmark_min_time=0.01
}

run_format() {
  local dirs=() d
  for d in core globalinit cli tests testing bench tools examples cost_functions \
           solvers python; do
    [ -d "$d" ] && dirs+=("$d")
  done
  local files=()
  mapfile -t files < <(find "${dirs[@]}" -type f \( -name '*.h' -o -name '*.cc' \) |
    LC_ALL=C sort)
  if [ ${#files[@]} -eq 0 ]; then
    echo "clang-format: no files"
    return 0
  fi
  echo "clang-format: checking ${#files[@]} files ($(clang-format --version))"
  local bad=() f
  for f in "${files[@]}"; do
    clang-format --dry-run -Werror "$f" >/dev/null 2>&1 || bad+=("$f")
  done
  if [ ${#bad[@]} -eq 0 ]; then
    echo "clang-format: all files formatted"
    return 0
  fi
  echo "clang-format: first differences in ${bad[0]}:"
  clang-format --dry-run "${bad[0]}" 2>&1 | head -n 12
  echo "clang-format: ${#bad[@]} files need formatting:"
  printf '  %s\n' "${bad[@]}"
  echo "clang-format: fix with: clang-format -i ${bad[*]}"
  return 1
}

run_portable_kernel() {
  local dir="$work/portable-build" t runner=()
  if command -v qemu-x86_64 >/dev/null 2>&1 && [ "$(uname -m)" = x86_64 ]; then
    runner=(qemu-x86_64 -cpu Westmere)
  else
    echo "portable-kernel: qemu-x86_64 not installed; running natively"
  fi
  # The default (dispatching) build: the same binaries run without AVX2 (and
  # with glibc's non-FMA libm). Emulation is ~10x slower: the noise-free
  # sizes sweep (5 min emulated; natively in ctest) is left out there.
  for t in sdwls_solver_test sdwls_brute_force_test sdwls_allocation_test; do
    RANGEPOSE_TEST_SCALE=0.2 "${runner[@]}" "$build_abs/bin/$t" \
      --gtest_filter='-Sizes/NoiseFreeTest.*' || return 1
  done
  "${runner[@]}" "$build_abs/bin/rangepose" \
    --input=examples/data/two_robots.json >"$work/portable-example.json" ||
    { cat "$work/portable-example.json"; return 1; }
  grep -q '"status": *"ok"' "$work/portable-example.json" || return 1
  echo "portable-kernel: ${runner[*]:-native} $build_abs/bin/rangepose: ok"
  cmake -S . -B "$dir" -DCMAKE_BUILD_TYPE="$BUILD_TYPE" \
    -DRANGEPOSE_BUILD_TESTS=ON -DRANGEPOSE_BUILD_EXAMPLES=OFF \
    -DRANGEPOSE_BUILD_BENCHMARKS=OFF -DRANGEPOSE_KERNEL_DISPATCH=OFF \
    >"$work/portable-configure.log" ||
    { cat "$work/portable-configure.log"; return 1; }
  if [ ${#runner[@]} -ne 0 ]; then
    # qemu ran the baseline clone above: the DISPATCH=OFF build compiles the
    # same baseline code alone, so building its kernel is the check.
    cmake --build "$dir" -j "$JOBS" --target rangepose_globalinit || return 1
    echo "portable-kernel: -DRANGEPOSE_KERNEL_DISPATCH=OFF builds"
    return 0
  fi
  cmake --build "$dir" -j "$JOBS" --target sdwls_solver_test \
    sdwls_brute_force_test sdwls_allocation_test || return 1
  # Without qemu: the baseline-only build natively.
  for t in sdwls_solver_test sdwls_brute_force_test sdwls_allocation_test; do
    RANGEPOSE_TEST_SCALE=0.2 "$dir/bin/$t" || return 1
  done
}

stage ctest run_ctest
stage portable-kernel run_portable_kernel
stage consumer run_consumer
example=examples/data/two_robots.json
if [ -f "$example" ]; then
  stage example run_example
  stage python-install run_python_install
else
  echo "run_tests: skipped: example ($example missing)"
fi
if [ "$bench" = ON ]; then
  stage bench run_bench
else
  echo "run_tests: skipped: bench (no bench/CMakeLists.txt)"
fi
stage clang-format run_format
if [ "${RANGEPOSE_SANITIZERS:-0}" = "1" ]; then
  stage sanitizers bash scripts/run_sanitized_tests.sh
  stage fuzz bash scripts/run_fuzz.sh
fi

elapsed=$(($(date +%s) - start_time))
echo "run_tests: checks passed: ${passed[*]:-none}"
if [ ${#failed[@]} -ne 0 ]; then
  echo "run_tests: checks FAILED: ${failed[*]} (${elapsed}s)" >&2
  exit 1
fi
echo "run_tests: all checks passed (${elapsed}s)"
