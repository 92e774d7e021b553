#!/usr/bin/env python3
"""Draws the libraries and what each may depend on as an SVG, from the CMakeLists files
themselves (their add_library / add_executable and target_link_libraries), so the picture
cannot drift from the build.

Usage: tools/draw_architecture.py [--out tools/architecture.svg] [--check]
  --check  exit 1 when the file on disk differs from what the build files draw.

Each library is a box in a row by its depth (a library sits one row above the deepest
library it links); an arrow runs from a library to each enclose library it links, and
the box lists its outside dependencies.
"""
import argparse
import os
import re
import sys
from xml.sax.saxutils import escape

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
CMAKE_FILES = ["control", "perception", "perception/io", "render", "sim", "sim/config", "tools/jobs", "tools"]
# Outside dependencies by the names people know them by.
OUTSIDE = {
    "Eigen3::Eigen": "Eigen", "yaml-cpp": "yaml-cpp", "nlohmann_json::nlohmann_json": "nlohmann-json",
    "apriltag::apriltag": "AprilTag", "apriltag::apriltag-utils": "AprilTag", "PkgConfig::OSMESA": "OSMesa",
    "PkgConfig::EGL": "EGL", "PkgConfig::ZSTD": "zstd", "PkgConfig::LZ4": "lz4", "SQLite::SQLite3": "sqlite3",
    "ZLIB::ZLIB": "zlib", "PkgConfig::FFMPEG": "FFmpeg", "CLI11::CLI11": "CLI11", "Threads::Threads": "threads",
}


def targets():
    """{target: (enclose deps, outside deps)} for the project's libraries and the CLI."""
    found = {}
    for folder in CMAKE_FILES:
        text = open(os.path.join(ROOT, folder, "CMakeLists.txt")).read()
        text = re.sub(r"#[^\n]*", "", text)
        for m in re.finditer(r"target_link_libraries\(\s*(\w+)(.*?)\)", text, re.S):
            name, body = m.group(1), m.group(2)
            if not (name.startswith("enclose_") or name == "enclose") or name == "enclose_options":
                continue
            words = body.replace("\n", " ").split()
            inner, outer = set(), set()
            for w in words:
                if w in ("PUBLIC", "PRIVATE", "INTERFACE", "enclose_options"):
                    continue
                if w.startswith("enclose::"):
                    inner.add(w.split("::")[1])
                elif w.startswith("opencv_"):
                    outer.add("OpenCV " + w[len("opencv_"):])
                elif w in OUTSIDE:
                    outer.add(OUTSIDE[w])
            key = "enclose (CLI)" if name == "enclose" else name[len("enclose_"):]
            deps, outs = found.get(key, (set(), set()))
            found[key] = (deps | inner, outs | outer)
    return found


def depth(name, graph, memo):
    if name not in memo:
        memo[name] = 1 + max((depth(d, graph, memo) for d in graph.get(name, ((), ()))[0] if d in graph), default=-1)
    return memo[name]


def draw(graph):
    memo = {}
    rows = {}
    for name in sorted(graph):
        rows.setdefault(depth(name, graph, memo), []).append(name)
    box_w, box_h, gap_x, gap_y = 250, 74, 24, 56
    width = max(len(r) for r in rows.values()) * (box_w + gap_x) + gap_x
    height = len(rows) * (box_h + gap_y) + gap_y + 30
    pos = {}
    for d, names in rows.items():
        total = len(names) * (box_w + gap_x) - gap_x
        x0 = (width - total) / 2
        y = height - 30 - (d + 1) * (box_h + gap_y)
        for i, n in enumerate(names):
            pos[n] = (x0 + i * (box_w + gap_x), y)
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0f}" height="{height:.0f}" '
           f'font-family="DejaVu Sans, sans-serif" font-size="11">',
           '<defs><marker id="a" viewBox="0 0 10 10" refX="10" refY="5" markerWidth="7" markerHeight="7" '
           'orient="auto"><path d="M0,0 L10,5 L0,10 z" fill="#555"/></marker></defs>',
           '<rect width="100%" height="100%" fill="white"/>',
           f'<text x="{gap_x}" y="20" font-size="13" font-weight="bold">enclose: libraries and what each links '
           '(drawn from the CMakeLists by tools/draw_architecture.py)</text>']
    for n in sorted(graph):
        x, y = pos[n]
        for d in sorted(graph[n][0]):
            if d not in pos:
                continue
            dx, dy = pos[d]
            out.append(f'<line x1="{x + box_w / 2:.1f}" y1="{y + box_h:.1f}" x2="{dx + box_w / 2:.1f}" '
                       f'y2="{dy:.1f}" stroke="#555" stroke-width="1.2" marker-end="url(#a)"/>')
    for n in sorted(graph):
        x, y = pos[n]
        fill = "#e8f0fb" if n != "enclose (CLI)" else "#fdf1dc"
        out.append(f'<rect x="{x:.1f}" y="{y:.1f}" width="{box_w}" height="{box_h}" rx="6" fill="{fill}" '
                   'stroke="#345"/>')
        label = n if n == "enclose (CLI)" else "enclose::" + n
        out.append(f'<text x="{x + 8:.1f}" y="{y + 17:.1f}" font-weight="bold">{escape(label)}</text>')
        # OpenCV's modules as one entry: "OpenCV core/imgproc".
        cv = sorted(o.split(" ")[1] for o in graph[n][1] if o.startswith("OpenCV "))
        outs = sorted([o for o in graph[n][1] if not o.startswith("OpenCV ")] + (["OpenCV " + "/".join(cv)] if cv else []))
        lines, line = [], ""
        for o in outs:
            if line and len(line) + len(o) + 2 > 40:
                lines.append(line)
                line = ""
            line += ("" if not line else ", ") + o
        if line:
            lines.append(line)
        for i, t in enumerate(lines[:3] or ["(no outside library)"]):
            out.append(f'<text x="{x + 8:.1f}" y="{y + 35 + 14 * i:.1f}" fill="#333">{escape(t)}</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.join(ROOT, "tools", "architecture.svg"))
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args()
    svg = draw(targets())
    if args.check:
        current = open(args.out).read() if os.path.exists(args.out) else ""
        if current != svg:
            print(f"draw_architecture: {args.out} is not what the CMakeLists draw: run tools/draw_architecture.py",
                  file=sys.stderr)
            return 1
        return 0
    with open(args.out, "w") as f:
        f.write(svg)
    return 0


if __name__ == "__main__":
    sys.exit(main())
