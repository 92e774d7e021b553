#!/usr/bin/env bash
# The house's habits, checked: clang-format (every C++ file tracked, .clang-format) and,
# with --tidy, clang-tidy's bugprone and performance checks (.clang-tidy) on every source
# file (build-tidy/compile_commands.json, configured without the unity build). Exit 1 on any
# finding.
# Usage: tools/lint.sh [--tidy]
set -euo pipefail
cd "$(dirname "$0")/.."
files=$(git ls-files '*.cpp' '*.hpp' '*.h')
echo "== clang-format --dry-run -Werror ($(echo "$files" | wc -l) files)"
# shellcheck disable=SC2086
clang-format-14 --dry-run -Werror $files
if [ "${1:-}" = "--tidy" ]; then
  # Its own configured tree, file by file: a unity build's compile_commands.json lists its
  # batches, not the files (configuring is enough, nothing is compiled).
  cmake -S . -B build-tidy -DENCLOSE_UNITY_BUILD=OFF -DCMAKE_BUILD_TYPE=Release >/dev/null
  # tests/consumer is its own CMake project (built against the installed tree).
  sources=$(git ls-files "*.cpp" | grep -v "^tests/consumer/")
  echo "== clang-tidy ($(echo "$sources" | wc -l) translation units, $(nproc) at a time)"
  # shellcheck disable=SC2086
  echo $sources | tr ' ' '\n' | xargs -P "$(nproc)" -n 4 clang-tidy-14 -p build-tidy --quiet --extra-arg=-std=c++17 2>/dev/null
fi
echo "lint: clean"
