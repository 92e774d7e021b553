#!/usr/bin/python3
"""How far a path-traced set's own sampling noise moves its edges: the same views rendered
twice with other Cycles seeds (make_cycles_set.py --seed-offset), both benchmarked from the
truth, each edge's line error compared between the two.

    /usr/bin/python3 tools/cycles/sampling_noise.py SET_A SET_B [--enclose build/enclose]
                     [--edge-method area,model]

A and B must hold the same views (B may hold only the first N of A's: --only N). An edge's
difference between the renders is the difference of two independent noises, so one
render's noise is its RMS over sqrt(2). Prints, per method, the edges compared, that
figure, and the largest difference.
"""

import argparse
import csv
import math
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))


def bench(enclose, image_set, methods, out):
    subprocess.run([enclose, "edge-bench", image_set, "--edge-method", methods, "--predict-from", "truth",
                    "--out", out, "--no-plots", "-q"], check=True)
    with open(os.path.join(out, "results.csv")) as f:
        return {(os.path.basename(r["file"]), r["method"]): r for r in csv.DictReader(f)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("set_a")
    ap.add_argument("set_b")
    ap.add_argument("--enclose", default=os.path.join(ROOT, "build", "enclose"))
    ap.add_argument("--edge-method", default="area,model")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        a = bench(args.enclose, args.set_a, args.edge_method, os.path.join(tmp, "a"))
        b = bench(args.enclose, args.set_b, args.edge_method, os.path.join(tmp, "b"))
    common = [k for k in b if k in a]
    if not common:
        sys.exit(f"sampling_noise.py: {args.set_a} and {args.set_b} share no image")
    for method in args.edge_method.split(","):
        diffs = []
        for key in common:
            if key[1] != method:
                continue
            for side in ("left", "right"):
                x, y = float(a[key][f"error_{side}_px"]), float(b[key][f"error_{side}_px"])
                if math.isfinite(x) and math.isfinite(y):
                    diffs.append((abs(x - y), key[0], side))
        if not diffs:
            print(f"{method}: no edge measured in both")
            continue
        rms = math.sqrt(sum(d * d for d, _, _ in diffs) / len(diffs))
        worst = max(diffs)
        print(f"{method}: {len(diffs)} edges, one render's noise {rms / math.sqrt(2):.4f} px "
              f"(RMS difference {rms:.4f} px), largest difference {worst[0]:.3f} px ({worst[1]} {worst[2]})")


if __name__ == "__main__":
    main()
