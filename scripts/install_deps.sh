#!/usr/bin/env bash
# Installs rangepose's build and test dependencies from Debian packages.
# Idempotent: packages already installed are left alone, and apt-get runs
# (update, then install) only when something is missing. Run as root, or as a
# user with sudo, on Debian 12. Set RANGEPOSE_SKIP_DEPS=1 to skip entirely.
# Extra packages may be given as arguments (scripts/sanitize_common.sh adds
# clang and its runtimes).
set -euo pipefail

if [ "${RANGEPOSE_SKIP_DEPS:-0}" = "1" ]; then
  echo "install_deps: skipped (RANGEPOSE_SKIP_DEPS=1)"
  exit 0
fi

packages=(
  build-essential cmake git
  libceres-dev libeigen3-dev libgoogle-glog-dev libgflags-dev
  libgtest-dev libgmock-dev libbenchmark-dev nlohmann-json3-dev
  clang-format gnuplot-nox zlib1g-dev
  python3-dev python3-pybind11 pybind11-dev python3-numpy python3-pytest
  python3-matplotlib
  qemu-user
  "$@"
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" ||
    missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install_deps: all packages present"
  exit 0
fi

SUDO=()
if [ "$(id -u)" -ne 0 ]; then
  if ! command -v sudo >/dev/null 2>&1; then
    echo "install_deps: missing packages: ${missing[*]}" >&2
    echo "install_deps: not root and no sudo; install them as root" >&2
    exit 1
  fi
  SUDO=(sudo env DEBIAN_FRONTEND=noninteractive)
fi

echo "install_deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
"${SUDO[@]}" apt-get update -qq
"${SUDO[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" \
  </dev/null
