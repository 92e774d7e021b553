#!/usr/bin/env python3
"""Plots of an edge-bench folder: tangent-line error against distance and against
noise, one series per method (error_vs_distance.png, error_vs_noise.png).

Usage: plot_edge_bench.py OUT_DIR (reads OUT_DIR/summary.json).
"""
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def plot(summary, key, xlabel, path):
    fig, (ax_rms, ax_bias) = plt.subplots(1, 2, figsize=(10, 4))
    for m in summary["methods"]:
        rows = m.get("by_" + key, {})
        xs = sorted(rows, key=float)
        xs = [x for x in xs if rows[x]["line_error_px"]["n"] > 0]
        if not xs:
            continue
        values = [float(x) for x in xs]
        ax_rms.plot(values, [rows[x]["line_error_px"]["rms"] for x in xs], "o-", label=m["method"])
        ax_bias.plot(values, [rows[x]["line_error_px"]["bias"] for x in xs], "o-", label=m["method"])
    ax_rms.set_xlabel(xlabel)
    ax_rms.set_ylabel("tangent-line RMS error [px]")
    ax_bias.set_xlabel(xlabel)
    ax_bias.set_ylabel("tangent-line bias [px] (+ outward)")
    for ax in (ax_rms, ax_bias):
        ax.grid(True, alpha=0.3)
        ax.legend()
    fig.suptitle(summary.get("name", ""))
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main():
    out = sys.argv[1]
    with open(os.path.join(out, "summary.json")) as f:
        summary = json.load(f)
    plot(summary, "distance", "distance [m]", os.path.join(out, "error_vs_distance.png"))
    plot(summary, "noise", "Gaussian noise [fraction of full scale]", os.path.join(out, "error_vs_noise.png"))


if __name__ == "__main__":
    main()
