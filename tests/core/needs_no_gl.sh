#!/bin/sh
# Fails when the ideal-only program given ($1, run on the scenario $2) loads an OpenGL,
# OSMesa or EGL library, OpenCV, AprilTag, FFmpeg or a bag library (zstd, lz4, sqlite3):
# everything the dynamic loader maps for it, transitively (ldd), and everything it
# actually loads while it runs a scenario, dlopen included (the loader's own account,
# LD_DEBUG=libs), not only its own NEEDED entries.
set -e
heavy="osmesa|libegl|libgl|libopengl|opencv|apriltag|libav|libzstd|liblz4|sqlite"
mapped="$(ldd "$1")"
echo "$mapped"
if echo "$mapped" | grep -iE "$heavy"; then
  echo "needs_no_gl: $1 maps a library the ideal loop must not need (above)" >&2
  exit 1
fi
loaded="$(LD_DEBUG=libs "$1" "$2" 2>&1 >/dev/null | sed -n 's/.*calling init: //p' | sort -u)"
echo "loaded while running $2:"
echo "$loaded"
if [ -z "$loaded" ]; then
  echo "needs_no_gl: the loader reported nothing for $1 (LD_DEBUG unsupported?)" >&2
  exit 1
fi
if echo "$loaded" | grep -iE "$heavy"; then
  echo "needs_no_gl: $1 loaded a library the ideal loop must not need while running (above)" >&2
  exit 1
fi
