#!/bin/sh
# Usage: loads_no_heavy_library.sh PROGRAM [ARGS...]
# Fails when PROGRAM maps or loads an OpenGL, OSMesa or EGL library, OpenCV, AprilTag,
# FFmpeg or a bag library (zstd, lz4, sqlite3): everything the dynamic loader maps for it,
# transitively (ldd), and everything it actually loads while it runs with ARGS, dlopen
# included (the loader's own account, LD_DEBUG=libs), not only its own NEEDED entries.
set -e
heavy="osmesa|libegl|libgl|libopengl|opencv|apriltag|libav|libzstd|liblz4|sqlite"
program="$1"
shift
mapped="$(ldd "$program")"
echo "$mapped"
if echo "$mapped" | grep -iE "$heavy"; then
  echo "loads_no_heavy_library: $program maps a library the ideal loop must not need (above)" >&2
  exit 1
fi
# The loader's account goes to its own files, so the program's output and exit status
# stay its own (set -e: a program that fails fails the check).
trace="$(mktemp -d)"
trap 'rm -rf "$trace"' EXIT
LD_DEBUG=libs LD_DEBUG_OUTPUT="$trace/ld" "$program" "$@"
loaded="$(cat "$trace"/ld.* 2>/dev/null | sed -n 's/.*calling init: //p' | sort -u)"
echo "loaded while running $program $*:"
echo "$loaded"
if [ -z "$loaded" ]; then
  echo "loads_no_heavy_library: the loader reported nothing for $program (LD_DEBUG unsupported?)" >&2
  exit 1
fi
if echo "$loaded" | grep -iE "$heavy"; then
  echo "loads_no_heavy_library: $program loaded a library the ideal loop must not need while running (above)" >&2
  exit 1
fi
