#!/usr/bin/env bash
# Installs the dependencies, builds the rangepose CLI (Release) and runs it on
# the bundled example, printing the relative pose as JSON:
#   bash scripts/run_example.sh [INPUT.json] [extra rangepose flags...]
# Settings (BUILD_DIR, BUILD_TYPE, JOBS, ...): see scripts/common.sh.
set -euo pipefail
# shellcheck source=scripts/common.sh
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

input="${1:-examples/data/two_robots.json}"
shift || true

install_deps
# Only the library, the CLI and the examples: tests and benchmarks are built by
# scripts/run_tests.sh.
configure_build -DRANGEPOSE_BUILD_EXAMPLES=ON -DRANGEPOSE_BUILD_TESTS=OFF \
  -DRANGEPOSE_BUILD_BENCHMARKS=OFF
build_all

cli="$BUILD_DIR/bin/rangepose"
if [ ! -x "$cli" ]; then
  echo "run_example: $cli was not built (is cli/ complete?)" >&2
  exit 1
fi
if [ ! -f "$input" ]; then
  echo "run_example: input file $input not found" >&2
  exit 2
fi
log "$cli --input=$input $*"
exec "$cli" --input="$input" "$@"
