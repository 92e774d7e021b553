#!/usr/bin/env python3
"""Figures of an edge-bench folder, from its per-image results.csv: tangent-line bias and
RMS error against distance and against noise, one series per method and image group
(noise is varied within a group; pooling groups would mix their distances), each point
labelled with its image count.

Usage: plot_edge_bench.py OUT_DIR (reads OUT_DIR/results.csv and summary.json);
writes error_vs_distance.png and error_vs_noise.png.
"""
import csv
import json
import math
import os
import sys
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

MARKERS = "os^Dv<>ph*"


def number(text):
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def line_errors(row):
    """The two tangent-line errors of a measured, detectable image [px]."""
    if row["valid"] != "1" or row["detectable"] != "1":
        return []
    return [e for e in (number(row["error_left_px"]), number(row["error_right_px"])) if math.isfinite(e)]


def series(rows, x_key, by_group):
    """{(method, group): {x: [errors]}}; group is '' when not split by group."""
    out = defaultdict(lambda: defaultdict(list))
    for r in rows:
        x = number(r[x_key])
        if not math.isfinite(x):
            continue
        out[(r["method"], r["group"] if by_group else "")][x].extend(line_errors(r))
    return out


def plot(rows, x_key, xlabel, by_group, title, path):
    data = series(rows, x_key, by_group)
    fig, (ax_bias, ax_rms) = plt.subplots(1, 2, figsize=(12, 4.6))
    methods = sorted({m for m, _ in data})
    groups = sorted({g for _, g in data})
    colours = {m: plt.cm.tab10.colors[k % 10] for k, m in enumerate(methods)}
    for (method, group), by_x in sorted(data.items()):
        xs = sorted(x for x, errs in by_x.items() if errs)
        if not xs:
            continue
        bias = [sum(by_x[x]) / len(by_x[x]) for x in xs]
        rms = [math.sqrt(sum(e * e for e in by_x[x]) / len(by_x[x])) for x in xs]
        label = method + (f", {group}" if group else "")
        style = dict(color=colours[method], marker=MARKERS[groups.index(group) % len(MARKERS)], ms=4, lw=1)
        ax_bias.plot(xs, bias, label=label, **style)
        ax_rms.plot(xs, rms, label=label, **style)
        for x, y in zip(xs, rms):  # each point's count of line measurements
            ax_rms.annotate(str(len(by_x[x])), (x, y), textcoords="offset points", xytext=(3, 3), fontsize=6,
                            color=colours[method])
    ax_bias.axhline(0, color="0.5", lw=0.7)
    ax_bias.set_ylabel("tangent-line bias [px] (+ outward)")
    ax_rms.set_ylabel("tangent-line RMS error [px] (n lines at each point)")
    for ax in (ax_bias, ax_rms):
        ax.set_xlabel(xlabel)
        ax.grid(True, alpha=0.3)
    handles, labels = ax_rms.get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="center right", fontsize=7, frameon=False)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0, 0.82, 1))
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    out = sys.argv[1]
    with open(os.path.join(out, "results.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    name = ""
    try:
        with open(os.path.join(out, "summary.json")) as f:
            name = json.load(f).get("name", "")
    except (OSError, ValueError):
        pass
    plot(rows, "distance", "distance [m]", False, f"{name}: tangent-line error against distance, all groups",
         os.path.join(out, "error_vs_distance.png"))
    plot(rows, "noise", "Gaussian noise sigma [fraction of full scale]", True,
         f"{name}: tangent-line error against noise, per group", os.path.join(out, "error_vs_noise.png"))
    print(f"plots: {out}/error_vs_distance.png, error_vs_noise.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
