#!/bin/sh
# Installs the build given ($1) into a fresh prefix, builds the consumer project ($2)
# against it with find_package(enclose CONFIG), runs it, and checks that the installed
# CLI takes its data from the prefix, not from the source tree; the consumer, which
# links the laws and the simulation core alone, loads no heavy library.
set -e
prefix="$(mktemp -d)"
trap 'rm -rf "$prefix"' EXIT
cmake --install "$1" --prefix "$prefix" > /dev/null
cmake -S "$2" -B "$prefix/consumer-build" -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_BUILD_TYPE=Release > /dev/null
cmake --build "$prefix/consumer-build" -j2 > /dev/null
"$prefix/consumer-build/consumer"
# The ideal-only consumer maps no OpenCV, GL, AprilTag, FFmpeg or bag library.
if ldd "$prefix/consumer-build/consumer" | grep -iE "osmesa|libegl|libgl|libopengl|opencv|apriltag|libav|libzstd|liblz4|sqlite"; then
  echo "build_consumer: the ideal-only consumer loads a library it does not need (above)" >&2
  exit 1
fi
version="$("$prefix/bin/enclose" --version)"
echo "$version"
case "$version" in
  *"(data: $prefix/share/enclose)"*) ;;
  *) echo "build_consumer: the installed CLI does not read $prefix/share/enclose" >&2; exit 1 ;;
esac
"$prefix/bin/enclose" render --out "$prefix/render" > /dev/null
test -f "$prefix/render/camera_1.png"
