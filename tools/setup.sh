#!/usr/bin/env bash
# Installs what enclose needs on Debian 12 (as root, only what is missing) and
# builds it. Usage: tools/setup.sh [--sanitize | --fuzz]
#   (build dir: build/, build-asan/, or build-fuzz/ with clang's libFuzzer targets only)
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(cmake g++ make pkg-config
  libeigen3-dev libyaml-cpp-dev nlohmann-json3-dev libcli11-dev libopencv-dev
  libosmesa6-dev libegl-dev libegl-mesa0 libgl1-mesa-dri libgl-dev libapriltag-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  python3 python3-matplotlib python3-yaml
  slurm-wlm munge)  # the sweep's Slurm backend test starts a single-node cluster

if [ "${1:-}" = "--fuzz" ]; then packages+=(clang-14 libclang-rt-14-dev); fi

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
if [ "${1:-}" = "--fuzz" ]; then
  # Only the libraries the parsers live in and the fuzz targets, instrumented by clang.
  CC=clang-14 CXX=clang++-14 cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DENCLOSE_FUZZ=ON \
    -DENCLOSE_BUILD_TESTS=OFF -DENCLOSE_BUILD_BENCHMARKS=OFF >/dev/null
  cmake --build build-fuzz -j"$(nproc)" --target fuzz_scenario fuzz_image_set_spec fuzz_labels fuzz_calibration \
    fuzz_telemetry
  exit 0
fi
cmake -S . -B "$build" "${flags[@]}" >/dev/null
cmake --build "$build" -j"$(nproc)"
