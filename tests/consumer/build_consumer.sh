#!/bin/sh
# Installs the build given ($1) into a fresh prefix, builds the consumer project ($2)
# against it with find_package(enclose CONFIG), runs it through $3 (which fails when the
# consumer, the laws and the simulation core alone, fails or loads a heavy library), and
# checks that the installed CLI takes its data from the prefix, not from the source tree.
set -e
prefix="$(mktemp -d)"
trap 'rm -rf "$prefix"' EXIT
cmake --install "$1" --prefix "$prefix" > /dev/null
cmake -S "$2" -B "$prefix/consumer-build" -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_BUILD_TYPE=Release > /dev/null
cmake --build "$prefix/consumer-build" -j2 > /dev/null
# The ideal-only consumer runs, and maps and loads no OpenCV, GL, AprilTag, FFmpeg or bag
# library ($3: tests/core/loads_no_heavy_library.sh).
sh "$3" "$prefix/consumer-build/consumer"
version="$("$prefix/bin/enclose" --version)"
echo "$version"
case "$version" in
  *"(data: $prefix/share/enclose)"*) ;;
  *) echo "build_consumer: the installed CLI does not read $prefix/share/enclose" >&2; exit 1 ;;
esac
"$prefix/bin/enclose" render --out "$prefix/render" > /dev/null
test -f "$prefix/render/camera_1.png"
