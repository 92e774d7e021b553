#!/usr/bin/env python3
"""Figures of an `enclose replay` folder.

Usage: plot_replay.py REPLAY_DIR. Reads measurements.csv (and commands.csv when the
replay ran a controller) and writes measurements.png: the measured bearing phi and
half subtended angle beta against time, each frame's status, and the commands.
"""
import csv
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def number(text):
    try:
        return float(text)
    except ValueError:
        return math.nan


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    run = sys.argv[1]
    rows = read_rows(os.path.join(run, "measurements.csv"))
    commands_path = os.path.join(run, "commands.csv")
    commands = read_rows(commands_path) if os.path.exists(commands_path) else []
    t = [number(r["time"]) for r in rows]
    valid = [r["valid"] == "1" for r in rows]
    panels = 3 if commands else 2
    fig, axes = plt.subplots(panels, 1, figsize=(10, 2.6 * panels), sharex=True)
    for ax, key, label in ((axes[0], "phi", "phi [rad]"), (axes[1], "beta", "beta [rad]")):
        ax.plot([x for x, ok in zip(t, valid) if ok], [number(r[key]) for r, ok in zip(rows, valid) if ok],
                ".", ms=2, label="measured (valid frames)")
        bad = [x for x, ok in zip(t, valid) if not ok]
        if bad:
            lo, hi = ax.get_ylim()
            ax.plot(bad, [lo] * len(bad), "|", color="tab:red", ms=8, label=f"no measurement ({len(bad)} frames)")
        ax.set_ylabel(label)
        ax.legend(fontsize=7, loc="upper right", framealpha=0.8)
    if commands:
        ct = [number(r["time"]) for r in commands]
        axes[2].plot(ct, [number(r["v"]) for r in commands], lw=0.8, label="v [m/s]")
        axes[2].plot(ct, [number(r["w"]) for r in commands], lw=0.8, label="w [rad/s]")
        axes[2].set_ylabel("command")
        axes[2].legend(fontsize=7, loc="upper right", framealpha=0.8)
    axes[-1].set_xlabel("t [s]")
    n_valid = sum(valid)
    axes[0].set_title(f"{os.path.basename(os.path.abspath(run))}: {n_valid} of {len(rows)} frames measured")
    fig.tight_layout()
    fig.savefig(os.path.join(run, "measurements.png"), dpi=110)
    plt.close(fig)
    print(f"plots: {run}/measurements.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
