#!/usr/bin/env python3
"""Plots of a sweep folder (enclose sweep): kept_rate.png (safety and precision kept
against each axis, 95% Wilson intervals; random axes in quantile bins), tail_errors.png
(distributions of the runs' tail errors), heatmap.png (two-axis grids: the safety-kept
rate per cell).

Usage: python3 tools/plot_sweep.py SWEEP_DIR
"""
import csv
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

Z = 1.959963984540054


def wilson(k, n):
    if n == 0:
        return 0.0, 1.0
    p = k / n
    centre = (p + Z * Z / (2 * n)) / (1 + Z * Z / n)
    half = Z / (1 + Z * Z / n) * math.sqrt(p * (1 - p) / n + Z * Z / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


def number(text):
    try:
        return float(text)
    except ValueError:
        return None


def rates_by(groups):
    """[(label, n, safety k, precision k)] for each group of finished rows."""
    out = []
    for label, rows in groups:
        n = len(rows)
        out.append((label, n, sum(r["safety_kept"] == "1" for r in rows), sum(r["precision_kept"] == "1" for r in rows)))
    return out


def axis_groups(rows, axis, is_grid, order):
    if is_grid:
        return [(v, [r for r in rows if r[axis] == v]) for v in order]
    values = sorted(number(r[axis]) for r in rows if number(r[axis]) is not None)
    if not values:
        return []
    bins = 5 if len(values) >= 25 else max(1, len(values) // 5)
    edges = [values[min(len(values) - 1, round(i * (len(values) - 1) / bins))] for i in range(bins + 1)]
    groups = []
    for i in range(bins):
        lo, hi = edges[i], edges[i + 1]
        sel = [r for r in rows if number(r[axis]) is not None and (lo <= number(r[axis]) <= hi if i == bins - 1 else lo <= number(r[axis]) < hi)]
        groups.append((f"{lo:.3g}-{hi:.3g}", sel))
    return groups


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    d = sys.argv[1]
    with open(os.path.join(d, "sweep_summary.json")) as f:
        summary = json.load(f)
    with open(os.path.join(d, "sweep.csv")) as f:
        all_rows = list(csv.DictReader(f))
    rows = [r for r in all_rows if r["state"] == "ok"]
    fixed = {"index", "seed", "state", "safety_kept", "precision_kept", "max_abs_e_radial_tail", "max_abs_e_alpha_tail",
             "max_abs_e_alpha_closing_tail", "min_safety_margin", "min_precision_margin", "barrier_guard_events",
             "min_robot_target_distance_m", "min_robot_robot_distance_m", "wall_time_s", "error"}
    axes = [k for k in (all_rows[0].keys() if all_rows else []) if k not in fixed]
    grid = summary.get("per_axis_value", {})
    title = f"{summary.get('sweep', '')}: {summary['finished']} of {summary['runs']} runs finished"

    if axes:
        fig, plots = plt.subplots(1, len(axes), figsize=(5 * len(axes), 4), squeeze=False)
        for ax, axis in zip(plots[0], axes):
            order = [e["value"] for e in grid[axis]] if axis in grid else None
            stats = rates_by(axis_groups(rows, axis, axis in grid, order))
            x = list(range(len(stats)))
            for off, (name, col) in enumerate((("safety kept", 2), ("precision kept", 3))):
                rate = [s[col] / s[1] if s[1] else float("nan") for s in stats]
                lo = [r - wilson(s[col], s[1])[0] if s[1] else 0 for r, s in zip(rate, stats)]
                hi = [wilson(s[col], s[1])[1] - r if s[1] else 0 for r, s in zip(rate, stats)]
                ax.errorbar([xi + 0.08 * (off - 0.5) for xi in x], rate, yerr=[lo, hi], fmt="o-", capsize=3, label=name)
            ax.set_xticks(x)
            ax.set_xticklabels([f"{s[0]}\n(n={s[1]})" for s in stats], fontsize=7)
            ax.set_xlabel(axis + ("" if axis in grid else " (quantile bins)"))
            ax.set_ylim(-0.05, 1.05)
            ax.set_ylabel("fraction of runs")
            ax.legend(fontsize=7)
        fig.suptitle(title + "; 95% Wilson intervals", fontsize=9)
        fig.tight_layout()
        fig.savefig(os.path.join(d, "kept_rate.png"), dpi=110)
        plt.close(fig)

    fig, plots = plt.subplots(1, 3, figsize=(13, 3.8))
    for ax, (col, name) in zip(plots, (("max_abs_e_radial_tail", "|e_beta| tail [rad]"),
                                       ("max_abs_e_alpha_tail", "|e_alpha| tail, controlled pairs [rad]"),
                                       ("max_abs_e_alpha_closing_tail", "|e_alpha| tail, closing pair [rad]"))):
        v = [number(r[col]) for r in rows if number(r[col]) is not None]
        if v:
            ax.hist(v, bins=min(40, max(5, len(v) // 5)), color="tab:blue")
        ax.set_xlabel(name)
        ax.set_ylabel("runs")
    fig.suptitle(title + " (last 10 s of each run)", fontsize=9)
    fig.tight_layout()
    fig.savefig(os.path.join(d, "tail_errors.png"), dpi=110)
    plt.close(fig)

    cells = summary.get("grid_cells")
    if cells:
        a0, a1 = cells["axes"]
        v0 = [e["value"] for e in grid[a0]]
        v1 = [e["value"] for e in grid[a1]]
        m = [[float("nan")] * len(v1) for _ in v0]
        for c in cells["cells"]:
            r = c["safety"]["rate"]
            m[v0.index(c["values"][0])][v1.index(c["values"][1])] = float("nan") if r is None else r
        fig, ax = plt.subplots(figsize=(1.2 * len(v1) + 3, 0.8 * len(v0) + 2))
        im = ax.imshow(m, vmin=0, vmax=1, cmap="RdYlGn", aspect="auto")
        for i in range(len(v0)):
            for j in range(len(v1)):
                if not math.isnan(m[i][j]):
                    ax.text(j, i, f"{m[i][j]:.2f}", ha="center", va="center", fontsize=8)
        ax.set_xticks(range(len(v1)))
        ax.set_xticklabels(v1, fontsize=8)
        ax.set_yticks(range(len(v0)))
        ax.set_yticklabels(v0, fontsize=8)
        ax.set_xlabel(a1)
        ax.set_ylabel(a0)
        fig.colorbar(im, ax=ax, label="safety kept (fraction of runs)")
        ax.set_title(title, fontsize=9)
        fig.tight_layout()
        fig.savefig(os.path.join(d, "heatmap.png"), dpi=110)
        plt.close(fig)
    print(f"plots: {d}/kept_rate.png, tail_errors.png" + (", heatmap.png" if cells else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
