#!/usr/bin/env python3
"""The figure of an error budget (enclose budget): budget.png, one panel per tail
figure (|e_beta|, |e_alpha| of the controlled pairs, the closing pair's |e_alpha|), a
bar per step at its value, the part the step adds over the one before shaded darker
(lighter where it takes away), so the tallest dark part is the term that dominates.

Usage: python3 tools/plot_budget.py BUDGET_DIR
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

PANELS = [("max_abs_e_beta_tail", "tail |e_beta| [rad]"),
          ("max_abs_e_alpha_tail", "tail |e_alpha|, controlled pairs [rad]"),
          ("max_abs_e_alpha_closing_tail", "tail |e_alpha|, closing pair [rad]")]


def number(text):
    try:
        return float(text)
    except ValueError:
        return None


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    d = sys.argv[1]
    with open(os.path.join(d, "budget.csv")) as f:
        rows = list(csv.DictReader(f))
    labels = [f"{r['step']}. {r['name']}" for r in rows]
    fig, axes = plt.subplots(len(PANELS), 1, figsize=(9, 2.6 * len(PANELS)), sharex=True)
    for ax, (key, title) in zip(axes, PANELS):
        values = [number(r[key]) if r["state"] == "ok" else None for r in rows]
        for i, v in enumerate(values):
            if v is None:
                ax.text(i, 0, r"$\times$ " + rows[i]["state"], ha="center", va="bottom", color="crimson", fontsize=8)
                continue
            before = values[i - 1] if i > 0 else None
            if before is None:
                ax.bar(i, v, color="#4c72b0")
                continue
            base = min(v, before)
            ax.bar(i, base, color="#a1b9de")
            # The step's own part: what it adds (dark) or takes away (hatched, up to the value before).
            if v >= before:
                ax.bar(i, v - before, bottom=before, color="#4c72b0")
            else:
                ax.bar(i, before - v, bottom=v, color="none", edgecolor="#4c72b0", hatch="///")
            ax.annotate(f"{v - before:+.2g}", (i, max(v, before)), ha="center", va="bottom", fontsize=7,
                        xytext=(0, 2), textcoords="offset points")
        ax.set_ylabel(title, fontsize=8)
        ax.grid(axis="y", alpha=0.3)
    axes[-1].set_xticks(range(len(labels)))
    axes[-1].set_xticklabels(labels, rotation=25, ha="right", fontsize=8)
    axes[0].set_title("Error budget: each step adds one imperfection (dark: its cost; hatched: a gain)", fontsize=9)
    fig.tight_layout()
    fig.savefig(os.path.join(d, "budget.png"), dpi=110)
    return 0


if __name__ == "__main__":
    sys.exit(main())
