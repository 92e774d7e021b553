#!/usr/bin/env bash
# Installs what enclose needs on Debian 12 (as root, only what is missing) and
# builds it. Usage: tools/setup.sh [--sanitize | --tsan | --lint]
#   (none)      build/: Release (gcc), the README's build.
#   --sanitize  build-asan/: clang, a Debug build (assertions on, -O1) under AddressSanitizer
#               and UndefinedBehaviorSanitizer, with the libFuzzer targets (tools/run_fuzzers.sh).
#   --tsan      build-tsan/: clang, ThreadSanitizer, only what the vision-loop and replay
#               tests need (sim_loop_test and the CLI).
#   --lint      installs clang-format and clang-tidy only (tools/lint.sh).
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(cmake g++ make pkg-config
  libeigen3-dev libyaml-cpp-dev nlohmann-json3-dev libcli11-dev libopencv-dev
  libosmesa6-dev libegl-dev libegl-mesa0 libgl1-mesa-dri libgl-dev libapriltag-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libavcodec-dev libavformat-dev libavutil-dev libswscale-dev  # H.264 video (enclose/jobs/h264_writer.hpp)
  libzstd-dev liblz4-dev libsqlite3-dev zlib1g-dev  # ROS 2 bags: MCAP chunks, sqlite3 storage
  libbz2-dev  # ROS 1 bags' bz2 chunks (lz4 as above)
  sqlite3  # the bag tests' .db3 files are written by the sqlite3 CLI
  python3 python3-matplotlib python3-yaml
  python3-camera-calibration-parsers python3-image-geometry  # ROS's own calibration reader and undistortion: tests/perception/field_calibrations_test.cpp
  python3-rosbag python3-roslz4 python3-sensor-msgs python3-geometry-msgs python3-nav-msgs python3-tf2-msgs
  # ^ ROS 1's own bag writer and messages: tests/bag_oracle/write_ros1_bag.py writes the ROS 1 bag tests' bags
  opencv-doc  # its example photographs and vtest.avi: the real-photograph, first-look and replay-threads tests, replay_bench
  slurm-wlm munge  # the sweep's Slurm backend test starts a single-node cluster
  chromium)        # the report page test opens report.html headless

# Node.js for the bag tests' independent MCAP / CDR writers (tests/bag_oracle): Debian's
# packages where no node and npm are on PATH (a NodeSource nodejs brings its own npm, and
# Debian's npm package conflicts with it).
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then packages+=(nodejs npm); fi

case "${1:-}" in
  --sanitize | --tsan) packages+=(clang-14 libclang-rt-14-dev) ;;
  --lint) packages=(git clang-format-14 clang-tidy-14) ;;
esac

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

if [ "${1:-}" = "--lint" ]; then exit 0; fi
# The bag tests' independent MCAP / CDR writers, pinned by tests/bag_oracle/package-lock.json.
if command -v npm >/dev/null && [ ! -d tests/bag_oracle/node_modules/@mcap/core ]; then
  (cd tests/bag_oracle && npm ci --no-audit --no-fund --loglevel=error)
fi
build=build
flags=(-DCMAKE_BUILD_TYPE=Release)
targets=(all)
if [ "${1:-}" = "--sanitize" ]; then
  # Debug: NDEBUG unset, so Eigen's and enclose's assertions run; -O1 keeps the suite fast;
  # line tables are all a sanitizer report needs (file and line per frame), at less compile and link time than -g.
  build=build-asan
  export CC=clang-14 CXX=clang++-14
  flags=(-DCMAKE_BUILD_TYPE=Debug "-DCMAKE_CXX_FLAGS_DEBUG=-gline-tables-only -O1" -DENCLOSE_FUZZ=ON -DENCLOSE_BUILD_BENCHMARKS=OFF)
fi
if [ "${1:-}" = "--tsan" ]; then
  build=build-tsan
  export CC=clang-14 CXX=clang++-14
  flags=(-DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-gline-tables-only -O1" -DENCLOSE_TSAN=ON
         -DENCLOSE_BUILD_BENCHMARKS=OFF)
  targets=(sim_loop_test enclose)
fi
cmake -S . -B "$build" "${flags[@]}" >/dev/null
cmake --build "$build" -j"$(nproc)" --target "${targets[@]}"
