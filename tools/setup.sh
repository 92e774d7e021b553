#!/usr/bin/env bash
# Installs what enclose needs on Debian 12 (as root, only what is missing) and
# builds it. Usage: tools/setup.sh [--sanitize]   (build dir: build/ or build-asan/)
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(cmake g++ make pkg-config
  libeigen3-dev libyaml-cpp-dev nlohmann-json3-dev libcli11-dev libopencv-dev
  libosmesa6-dev libegl-dev libegl-mesa0 libgl1-mesa-dri libgl-dev libapriltag-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  python3 python3-matplotlib python3-yaml
  slurm-wlm munge)  # the sweep's Slurm backend test starts a single-node cluster

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  if [ "$(id -u)" != 0 ]; then echo "setup: run as root to install packages" >&2; exit 1; fi
  apt-get update -q
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

build=build
flags=(-DCMAKE_BUILD_TYPE=Release)
if [ "${1:-}" = "--sanitize" ]; then
  build=build-asan
  flags=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DENCLOSE_SANITIZE=ON -DENCLOSE_BUILD_BENCHMARKS=OFF)
fi
cmake -S . -B "$build" "${flags[@]}" >/dev/null
cmake --build "$build" -j"$(nproc)"
