#!/usr/bin/env python3
"""Long work, as a benchmark (not CI): a one-hour simulated vision run and a 10^4-run
ideal sweep. Memory must stay flat and the outputs whole.

While each command runs, the resident memory of its whole process tree (the command,
its render processes, a sweep's workers; VmRSS from /proc) is sampled every second. The
report gives it at a tenth, half and the end of the command's wall time, its peak, and
how the mean over the last 45 % of the time compares with the mean over the 45 % before
(after the first tenth, start-up; flat: within 10 %); then it checks
the outputs: every CSV whole-row (the fault corpus's check), every JSON parseable, the
sweep's table one row per run.

Usage: long_runs.py ENCLOSE SOURCE_DIR [--vision-seconds 3600] [--sweep-runs 10000]
       [--only vision|sweep] [--keep DIR]
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "faults"))
from fault_corpus import check_csv  # noqa: E402


def tree_rss_kib(pid):
    """VmRSS of `pid` and its descendants, KiB."""
    children = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                ppid = int(f.read().rsplit(")", 1)[1].split()[1])
            children.setdefault(ppid, []).append(int(entry))
        except (OSError, ValueError, IndexError):
            continue
    total, todo = 0, [pid]
    while todo:
        p = todo.pop()
        todo += children.get(p, [])
        try:
            with open(f"/proc/{p}/status") as f:
                for line in f:
                    if line.startswith("VmRSS:"):
                        total += int(line.split()[1])
        except OSError:
            pass
    return total


def watch(cmd):
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    samples = []
    while proc.poll() is None:
        samples.append((time.monotonic() - t0, tree_rss_kib(proc.pid)))
        time.sleep(1.0)
    err = proc.stderr.read().decode("utf-8", "replace")
    return proc.returncode, time.monotonic() - t0, samples, err


def memory_report(name, wall, samples):
    samples = [s for s in samples if s[1] > 0]  # a sample taken as the process exited reads nothing
    if not samples:
        return f"{name}: no memory samples", True
    at = lambda f: min(samples, key=lambda s: abs(s[0] - f * wall))[1] / 1024  # noqa: E731
    # Start-up (the renderer's contexts, the first frames) is the first tenth: the rest is
    # split in two halves, whose means are compared.
    first_half = [s[1] for s in samples if 0.1 * wall <= s[0] <= 0.55 * wall]
    second_half = [s[1] for s in samples if s[0] > 0.55 * wall]
    first = sum(first_half) / max(1, len(first_half))
    second = sum(second_half) / max(1, len(second_half))
    growth = (second - first) / first if first else 0.0
    peak = max(s[1] for s in samples) / 1024
    flat = abs(growth) <= 0.10
    return (f"{name}: {wall:.0f} s wall; RSS {at(0.1):.0f} MiB at 10 %, {at(0.5):.0f} at 50 %, {at(1.0):.0f} at the "
            f"end, peak {peak:.0f}; the last 45 %'s mean {100 * growth:+.1f} % on the 45 % before "
            f"({'flat' if flat else 'GROWING'})"), flat


def whole_outputs(folder):
    problems = []
    for root, _dirs, files in os.walk(folder):
        for name in files:
            path = os.path.join(root, name)
            rel = os.path.relpath(path, folder)
            if name.endswith(".csv"):
                with open(path, "rb") as f:
                    problems += check_csv(rel, f.read())
            elif name.endswith(".json"):
                try:
                    with open(path) as f:
                        json.load(f)
                except Exception as e:  # noqa: BLE001
                    problems.append(f"{rel}: not valid JSON ({e})")
    return problems


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("enclose")
    ap.add_argument("source")
    ap.add_argument("--vision-seconds", type=float, default=3600)
    ap.add_argument("--sweep-runs", type=int, default=10000)
    ap.add_argument("--only", choices=["vision", "sweep"])
    ap.add_argument("--keep")
    opt = ap.parse_args()
    source = os.path.realpath(opt.source)
    work = opt.keep or tempfile.mkdtemp(prefix="enclose_long_")
    os.makedirs(work, exist_ok=True)
    ok = True
    try:
        if opt.only in (None, "vision"):
            out = os.path.join(work, "vision")
            rc, wall, samples, err = watch([opt.enclose, "run", f"{source}/datasets/scenarios/paper_gazebo_vision.yaml",
                                            "--duration", str(opt.vision_seconds), "--no-video", "--no-plots", "-q",
                                            "--out", out])
            line, flat = memory_report(f"vision run, {opt.vision_seconds:.0f} s simulated", wall, samples)
            problems = whole_outputs(out) if rc == 0 else [f"exit {rc}: {err.strip()[-300:]}"]
            if rc == 0:
                with open(os.path.join(out, "summary.json")) as f:
                    s = json.load(f)
                line += f"; simulated until {s['simulated_until_s']:.0f} s, {s['steps']} steps"
            print(line + ("; outputs whole" if not problems else "; " + "; ".join(problems[:5])))
            ok &= flat and not problems
        if opt.only in (None, "sweep"):
            spec = os.path.join(work, "long_sweep.yaml")
            with open(spec, "w") as f:
                f.write(f"name: long_sweep\nbase: {source}/datasets/scenarios/paper_matlab.yaml\n"
                        "set: {duration: 20}\nrandom:\n  controller.eps: {uniform: [0.005, 0.02]}\n"
                        f"samples: {opt.sweep_runs}\nseed: 1\noutputs: summary\n")
            out = os.path.join(work, "sweep")
            rc, wall, samples, err = watch([opt.enclose, "sweep", spec, "--no-plots", "-q", "--out", out])
            line, flat = memory_report(f"ideal sweep, {opt.sweep_runs} runs", wall, samples)
            problems = [] if rc == 0 else [f"exit {rc}: {err.strip()[-300:]}"]
            if rc == 0:
                with open(os.path.join(out, "sweep.csv")) as f:
                    rows = sum(1 for _ in f) - 1
                if rows != opt.sweep_runs:
                    problems.append(f"sweep.csv has {rows} rows, not {opt.sweep_runs}")
                with open(os.path.join(out, "sweep.csv"), "rb") as f:
                    problems += check_csv("sweep.csv", f.read())
                line += f"; {opt.sweep_runs / wall:.1f} runs/s"
            print(line + ("; outputs whole" if not problems else "; " + "; ".join(problems[:5])))
            ok &= flat and not problems
    finally:
        if not opt.keep:
            shutil.rmtree(work, ignore_errors=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
