#!/bin/sh
# Fails when the program given needs an OpenGL, OSMesa or EGL library (its ELF NEEDED
# entries, what the dynamic loader would load for it).
set -e
needed="$(readelf -d "$1" | grep NEEDED)"
echo "$needed"
if echo "$needed" | grep -iE "osmesa|libegl|libgl|libopengl"; then
  echo "needs_no_gl: $1 links a GL library" >&2
  exit 1
fi
