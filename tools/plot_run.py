#!/usr/bin/env python3
"""Plots of one run folder in the manner of the paper's Figs. 2-4.

Usage: plot_run.py RUN_DIR. Reads trajectory.csv, summary.json and config.yaml
(for the safety bounds) and writes trajectories.png, inputs.png and errors.png.
"""
import csv
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read_columns(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, data = rows[0], rows[1:]
    # An interrupted run may end in a partial line: keep whole rows only.
    data = [r for r in data if len(r) == len(header)]
    return {name: [float(r[k]) for r in data] for k, name in enumerate(header)}


def robot_count(cols):
    n = 0
    while f"x_{n + 1}" in cols:
        n += 1
    return n


def plot_trajectories(cols, n, r0, out):
    fig, ax = plt.subplots(figsize=(7, 6))
    ax.plot(cols["x0"], cols["y0"], "k--", lw=1, label="target")
    colors = plt.cm.tab10.colors
    for i in range(1, n + 1):
        ax.plot(cols[f"x_{i}"], cols[f"y_{i}"], color=colors[(i - 1) % 10], lw=1, label=f"robot {i}")
    t = cols["t"]
    for frac in (0.0, 0.33, 0.66, 1.0):
        k = min(len(t) - 1, int(frac * (len(t) - 1)))
        xs = [cols[f"x_{i}"][k] for i in range(1, n + 1)]
        ys = [cols[f"y_{i}"][k] for i in range(1, n + 1)]
        ax.plot(xs + xs[:1], ys + ys[:1], "-", color="0.6", lw=0.8)
        for i in range(n):
            ax.plot(xs[i], ys[i], "o", color=colors[i % 10], ms=4)
        ax.add_patch(plt.Circle((cols["x0"][k], cols["y0"][k]), r0, fill=False, color="k", lw=1))
        ax.annotate(f"t={t[k]:.0f}s", (cols["x0"][k], cols["y0"][k] + r0 * 1.2), ha="center", fontsize=7)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("Robot and target trajectories with formation snapshots")
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def plot_inputs(cols, n, out):
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i in range(1, n + 1):
        axes[0].plot(cols["t"], cols[f"v_{i}"], lw=1, label=f"v_{i}")
        axes[1].plot(cols["t"], cols[f"w_{i}"], lw=1, label=f"w_{i}")
    axes[0].set_ylabel("v [m/s]")
    axes[1].set_ylabel("w [rad/s]")
    axes[1].set_xlabel("t [s]")
    axes[0].legend(fontsize=7, ncol=n)
    axes[0].set_title("Control inputs")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def plot_errors(cols, n, summary, bounds, out):
    radial = "beta" if f"e_beta_1" in cols else "rho"
    heading = "e_theta_1" in cols  # Remark 6: the heading loop's error and funnel
    fig, axes = plt.subplots(3 if heading else 2, 1, figsize=(9, 9.5 if heading else 7), sharex=True)
    t = cols["t"]
    colors = plt.cm.tab10.colors
    for i in range(1, n + 1):
        c = colors[(i - 1) % 10]
        axes[0].plot(t, cols[f"e_{radial}_{i}"], color=c, lw=1, label=f"e_{radial},{i}")
        axes[0].plot(t, cols[f"lo_{radial}_{i}"], color=c, lw=0.6, ls=":")
        axes[0].plot(t, cols[f"hi_{radial}_{i}"], color=c, lw=0.6, ls=":")
        if i < n:
            axes[1].plot(t, cols[f"e_alpha_{i}"], color=c, lw=1, label=f"e_alpha,{i}")
            axes[1].plot(t, cols[f"lo_alpha_{i}"], color=c, lw=0.6, ls=":")
            axes[1].plot(t, cols[f"hi_alpha_{i}"], color=c, lw=0.6, ls=":")
        if heading:
            axes[2].plot(t, cols[f"e_theta_{i}"], color=c, lw=1, label=f"e_theta,{i}")
            axes[2].plot(t, cols[f"lo_theta_{i}"], color=c, lw=0.6, ls=":")
            axes[2].plot(t, cols[f"hi_theta_{i}"], color=c, lw=0.6, ls=":")
    for ax, key in ((axes[0], radial), (axes[1], "alpha")):
        for lo, hi in bounds.get(key, []):
            ax.axhline(-lo, color="r", lw=0.8, ls="--")
            ax.axhline(hi, color="r", lw=0.8, ls="--")
    axes[0].set_ylabel(f"e_{radial}")
    axes[1].set_ylabel("e_alpha [rad]")
    if heading:
        # Remark 6's feasibility bound: cos(e_theta) > 0.
        for y in (-math.pi / 2, math.pi / 2):
            axes[2].axhline(y, color="r", lw=0.8, ls="--")
        axes[2].set_ylabel("e_theta [rad]")
        axes[2].legend(fontsize=7, ncol=n)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(
        f"{summary.get('scenario', '')}: errors (solid), funnels (dotted), safety bounds (red dashed)")
    axes[0].legend(fontsize=7, ncol=n)
    axes[1].legend(fontsize=7, ncol=n)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def safety_bounds(config_path):
    """(eL, eU) per robot and per controlled pair from the resolved config (flow maps)."""
    try:
        import yaml  # python3-yaml; optional
    except ImportError:
        return {}
    with open(config_path) as f:
        cfg = yaml.safe_load(f)
    out = {"beta": [], "rho": [], "alpha": []}
    for r in cfg["robots"]["list"]:
        for key in ("beta", "rho", "alpha"):
            if key in r:
                b = r[key]
                out[key].append((b["desired"] - b["min"], b["max"] - b["desired"]))
    return {k: sorted(set(v)) for k, v in out.items()}


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    run = sys.argv[1]
    cols = read_columns(os.path.join(run, "trajectory.csv"))
    with open(os.path.join(run, "summary.json")) as f:
        summary = json.load(f)
    n = robot_count(cols)
    bounds = safety_bounds(os.path.join(run, "config.yaml"))
    r0 = 1.0
    try:
        import yaml

        with open(os.path.join(run, "config.yaml")) as f:
            r0 = float(yaml.safe_load(f)["target"]["radius"])
    except Exception:  # the radius only sizes a drawing
        pass
    plot_trajectories(cols, n, r0, os.path.join(run, "trajectories.png"))
    plot_inputs(cols, n, os.path.join(run, "inputs.png"))
    plot_errors(cols, n, summary, bounds, os.path.join(run, "errors.png"))
    print(f"plots: {run}/trajectories.png, inputs.png, errors.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
