#!/usr/bin/env python3
"""Figures of one run folder, in the manner of the paper's Figs. 2-4.

Usage: plot_run.py RUN_DIR. Reads trajectory.csv, summary.json, config.yaml (each robot's
safety bounds, the actuator limits) and events.csv (barrier-guard events), and writes
trajectories.png, inputs.png and errors.png.
"""
import csv
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def colour(i):
    """Robot i's colour (1-based): tab10, then tab20b and tab20c, so 40 robots never repeat."""
    palette = list(plt.cm.tab10.colors) + list(plt.cm.tab20b.colors) + list(plt.cm.tab20c.colors)
    return palette[(i - 1) % len(palette)]


def read_columns(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, data = rows[0], rows[1:]
    # An interrupted run may end in a partial line: keep whole rows only.
    data = [r for r in data if len(r) == len(header)]
    return {name: [float(r[k]) for r in data] for k, name in enumerate(header)}


MAX_EVENT_MARKS = 100_000


def read_events(path, expected):
    """events.csv's rows, every k-th of them when there are more than MAX_EVENT_MARKS (a
    saturated run can log millions): (rows, k)."""
    if not os.path.exists(path):
        return [], 1
    stride = max(1, math.ceil(expected / MAX_EVENT_MARKS))
    rows = []
    with open(path, newline="") as f:
        header = f.readline().strip().split(",")
        for k, line in enumerate(f):
            if k % stride:
                continue
            cells = line.rstrip("\n").split(",")
            if len(cells) == len(header):
                rows.append(dict(zip(header, cells)))
    return rows, stride


def read_config(path):
    try:
        import yaml  # python3-yaml
    except ImportError:
        return {}
    try:
        with open(path) as f:
            return yaml.safe_load(f) or {}
    except OSError:
        return {}


def robot_count(cols):
    n = 0
    while f"x_{n + 1}" in cols:
        n += 1
    return n


def error_bounds(cfg, key, n):
    """Per robot (or pair) i = 1..n: (-eL, eU) of its safety bounds, None where unknown.
    The closing pair's (n, 1) are implied by (10): 2 pi minus the others' sums."""
    robots = (cfg.get("robots") or {}).get("list") or []
    out = [None] * (n + 1)
    for i, r in enumerate(robots[:n], start=1):
        b = r.get(key) if isinstance(r, dict) else None
        if b:
            out[i] = (b["min"] - b["desired"], b["max"] - b["desired"])
    if key == "alpha" and all(out[i] for i in range(1, n)):
        pairs = [robots[i - 1]["alpha"] for i in range(1, n)]
        lo = 2 * math.pi - sum(p["max"] for p in pairs)
        hi = 2 * math.pi - sum(p["min"] for p in pairs)
        des = 2 * math.pi - sum(p["desired"] for p in pairs)
        out[n] = (lo - des, hi - des)
    return out


def title_numbers(summary, radial, unit):
    def f(key, u):
        v = summary.get(key)
        return "n/a" if v is None else f"{v:.3g} {u}"
    kept = lambda key: "VIOLATED" if summary.get(key) else "kept"  # noqa: E731
    return (f"tail |e_{radial}| {f(f'max_abs_e_{radial}_tail', unit)}, |e_alpha| {f('max_abs_e_alpha_tail', 'rad')} "
            f"(closing pair {f('max_abs_e_alpha_closing_tail', 'rad')}); safety {kept('violated_safety')}, "
            f"precision {kept('violated_precision')}")


def outside_legend(ax, **kw):
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, borderaxespad=0.0, **kw)


def plot_trajectories(cols, n, r0, summary, out):
    xs = cols["x0"] + [x for i in range(1, n + 1) for x in cols[f"x_{i}"]]
    ys = cols["y0"] + [y for i in range(1, n + 1) for y in cols[f"y_{i}"]]
    pad = r0 + 0.5
    x0, x1, y0, y1 = min(xs) - pad, max(xs) + pad, min(ys) - pad, max(ys) + pad
    # The figure takes the data's aspect (equal axes without blank bands), within reason.
    aspect = max(0.4, min(2.5, (x1 - x0) / max(1e-9, y1 - y0)))
    fig, ax = plt.subplots(figsize=(5.5 * aspect + 1.8 if aspect < 1.4 else 9.5, 5.5 if aspect < 1.4 else 9.5 / aspect))
    ax.plot(cols["x0"], cols["y0"], "k--", lw=1, label="target centre")
    for i in range(1, n + 1):
        ax.plot(cols[f"x_{i}"], cols[f"y_{i}"], color=colour(i), lw=1, label=f"robot {i}")
    t = cols["t"]
    for frac in (0.0, 0.33, 0.66, 1.0):
        k = min(len(t) - 1, int(frac * (len(t) - 1)))
        px = [cols[f"x_{i}"][k] for i in range(1, n + 1)]
        py = [cols[f"y_{i}"][k] for i in range(1, n + 1)]
        ax.plot(px + px[:1], py + py[:1], "-", color="0.6", lw=0.8)
        for i in range(n):
            ax.plot(px[i], py[i], "o", color=colour(i + 1), ms=4)
        ax.add_patch(plt.Circle((cols["x0"][k], cols["y0"][k]), r0, fill=False, color="k", lw=1))
        ax.annotate(f"t = {t[k]:.0f} s", (cols["x0"][k], cols["y0"][k] + r0 * 1.2), ha="center", fontsize=7)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{summary.get('scenario', '')}: trajectories, formation at 4 times (grey)", fontsize=9)
    outside_legend(ax)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def plot_inputs(cols, n, cfg, summary, out):
    robots = cfg.get("robots") or {}
    limits = {"v": robots.get("max_speed"), "w": robots.get("max_turn_rate")}
    saturated = {r["robot"]: r.get("saturated_commands", 0) for r in summary.get("robots", [])}
    fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for i in range(1, n + 1):
        sat = saturated.get(i, 0)
        axes[0].plot(cols["t"], cols[f"v_{i}"], lw=1, color=colour(i),
                     label=f"robot {i}" + (f" ({sat} saturated)" if sat else ""))
        axes[1].plot(cols["t"], cols[f"w_{i}"], lw=1, color=colour(i), label=f"robot {i}")
    for ax, key, unit in ((axes[0], "v", "m/s"), (axes[1], "w", "rad/s")):
        lim = limits[key]
        if isinstance(lim, (int, float)) and math.isfinite(lim):
            for y in (-lim, lim):
                ax.axhline(y, color="r", lw=0.9, ls="--", label="actuator limit" if y > 0 else None)
        ax.set_ylabel(f"{key} [{unit}]")
        ax.grid(True, alpha=0.3)
        outside_legend(ax)
    axes[1].set_xlabel("t [s]")
    axes[0].set_title(f"{summary.get('scenario', '')}: commands after the actuator limits", fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def mark_crossings(ax, t, e, lo, hi, c, labelled):
    """Samples outside their funnel: the precision constraint crossed."""
    xs = [t[k] for k in range(len(t)) if e[k] < lo[k] or e[k] > hi[k]]
    ys = [e[k] for k in range(len(t)) if e[k] < lo[k] or e[k] > hi[k]]
    if xs:
        ax.plot(xs, ys, "x", color=c, ms=5, mew=1.2, label=None if labelled else "funnel crossed")
    return bool(xs)


def plot_errors(cols, n, summary, cfg, events, stride, out):
    radial = "beta" if "e_beta_1" in cols else "rho"
    unit = "rad" if radial == "beta" else "m"
    heading = "e_theta_1" in cols  # Remark 6: the heading loop's error and funnel
    fig, axes = plt.subplots(3 if heading else 2, 1, figsize=(11, 9.5 if heading else 7), sharex=True)
    t = cols["t"]
    bounds = {"radial": error_bounds(cfg, radial, n), "alpha": error_bounds(cfg, "alpha", n)}
    crossed = guarded = False
    for i in range(1, n + 1):
        c = colour(i)
        e, lo, hi = cols[f"e_{radial}_{i}"], cols[f"lo_{radial}_{i}"], cols[f"hi_{radial}_{i}"]
        axes[0].plot(t, e, color=c, lw=1, label=f"robot {i}")
        axes[0].plot(t, lo, color=c, lw=0.6, ls=":")
        axes[0].plot(t, hi, color=c, lw=0.6, ls=":")
        crossed = mark_crossings(axes[0], t, e, lo, hi, c, crossed) or crossed
        closing = i == n
        e, lo, hi = cols[f"e_alpha_{i}"], cols[f"lo_alpha_{i}"], cols[f"hi_alpha_{i}"]
        pair = f"({i},{1 if closing else i + 1})"
        axes[1].plot(t, e, color=c, lw=1, ls="--" if closing else "-",
                     label=f"pair {pair} implied by (10)" if closing else f"pair {pair}")
        if not closing:
            axes[1].plot(t, lo, color=c, lw=0.6, ls=":")
            axes[1].plot(t, hi, color=c, lw=0.6, ls=":")
            crossed = mark_crossings(axes[1], t, e, lo, hi, c, crossed) or crossed
        for ax, key in ((axes[0], "radial"), (axes[1], "alpha")):
            b = bounds[key][i]
            if b:
                for y in b:
                    ax.axhline(y, color=c, lw=0.7, ls=(0, (6, 3)), alpha=0.8)
        if heading:
            axes[2].plot(t, cols[f"e_theta_{i}"], color=c, lw=1, label=f"robot {i}")
            axes[2].plot(t, cols[f"lo_theta_{i}"], color=c, lw=0.6, ls=":")
            axes[2].plot(t, cols[f"hi_theta_{i}"], color=c, lw=0.6, ls=":")
    # Barrier-guard events: where the guard held a measured error inside its funnel.
    panel = {f"guard_{radial}": 0, "guard_alpha": 1, "guard_theta": 2 if heading else None}
    marks = {}  # (panel, robot) -> ([t], [e]): one scatter each, however many events
    for ev in events:
        k = panel.get(ev["event"])
        if k is not None:
            ts, es = marks.setdefault((k, int(ev["robot"])), ([], []))
            ts.append(float(ev["t"]))
            es.append(float(ev["e_measured"]))
    for (k, robot), (ts, es) in sorted(marks.items()):
        axes[k].scatter(ts, es, marker="v", s=12, facecolors="none", edgecolors=[colour(robot)], linewidths=0.7,
                        label=None if guarded else "barrier-guard event" + (f" (1 in {stride} shown)" if stride > 1 else ""),
                        rasterized=len(ts) > 2000)
        guarded = True
    axes[0].plot([], [], color="0.3", lw=0.6, ls=":", label="funnel")
    axes[0].plot([], [], color="0.3", lw=0.7, ls=(0, (6, 3)), label="safety bounds")
    axes[0].set_ylabel(f"e_{radial} [{unit}]")
    axes[1].set_ylabel("e_alpha [rad]")
    if heading:
        # Remark 6's feasibility bound: cos(e_theta) > 0.
        for y in (-math.pi / 2, math.pi / 2):
            axes[2].axhline(y, color="r", lw=0.8, ls="--", label="|e_theta| = pi/2" if y > 0 else None)
        axes[2].set_ylabel("e_theta [rad]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        outside_legend(ax)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(f"{summary.get('scenario', '')}: " + title_numbers(summary, radial, unit), fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    run = sys.argv[1]
    cols = read_columns(os.path.join(run, "trajectory.csv"))
    with open(os.path.join(run, "summary.json")) as f:
        summary = json.load(f)
    cfg = read_config(os.path.join(run, "config.yaml"))
    events, stride = read_events(os.path.join(run, "events.csv"),
                                 summary.get("barrier_guard_events", 0) + summary.get("invalid_measurements", 0))
    n = robot_count(cols)
    r0 = float((cfg.get("target") or {}).get("radius", 1.0))
    plot_trajectories(cols, n, r0, summary, os.path.join(run, "trajectories.png"))
    plot_inputs(cols, n, cfg, summary, os.path.join(run, "inputs.png"))
    plot_errors(cols, n, summary, cfg, events, stride, os.path.join(run, "errors.png"))
    print(f"plots: {run}/trajectories.png, inputs.png, errors.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
