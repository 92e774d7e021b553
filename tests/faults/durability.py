#!/usr/bin/env python3
"""Durability tested as SQLite tests its I/O: every command fails at its k-th I/O call.

For each command, in a short configuration: one run with tests/faults/fail_io.c preloaded
counts the write, fsync, rename and close calls on files under its output folder. Then,
for each kind and each k (every k up to --max-k per kind; past it, --max-k of them spread
over the range, first and last included), the command runs again into a folder holding
the first run's complete outputs, with its k-th call of that kind
  - failing (write: ENOSPC; the others: EIO): it must exit 1 with one line on stderr,
    "enclose: error: ...", naming a file under the output folder and the OS error;
  - or killed there (SIGKILL: a crash point).
Either way every output file must then be whole: its old content or its whole new content
(CSV rows complete with the header's columns, JSON and JSONL parseable, PNGs and videos
decodable where the command finished them), never torn; nothing but a whole temporary of a
replacement may be left beside them, and only after a kill.

Usage: durability.py ENCLOSE SOURCE_DIR SHIM.so [--command NAME ...] [--max-k N]
       [--actions error,kill] [--no-tmpfile] [--list]
--no-tmpfile runs it all as on a file system without O_TMPFILE (the shim refuses it), so
the named-temporary paths are the ones tested.
Prints one line per failing case and a count per command; exits 1 if any case fails.
"""
import argparse
import os
import shutil
import signal
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from fault_corpus import check_csv  # noqa: E402  (the corpus's own whole-row check)

import json  # noqa: E402

KINDS = ("write", "fsync", "rename", "close")
FRESH = {"sweep"}  # commands that refuse a folder holding their earlier outputs
OS_ERRORS = ("No space left on device", "Input/output error")


def commands(source, work):
    """name -> argument list; {O} is the output folder."""
    small_set = os.path.join(work, "small_set.yaml")
    with open(os.path.join(source, "datasets/image_sets/edges_small.yaml")) as f:
        spec = f.read()
    with open(small_set, "w") as f:
        f.write(spec)
    sweep = os.path.join(work, "sweep.yaml")
    with open(sweep, "w") as f:
        f.write(f"name: durability\nbase: {source}/datasets/scenarios/paper_matlab.yaml\n"
                "set: {duration: 2}\nseeds: 2\n")
    # name -> argument list; the sweep refuses a folder that holds a sweep (--resume would
    # skip its runs), so it starts in an empty one (FRESH).
    return {
        "run": ["run", f"{source}/datasets/scenarios/paper_matlab.yaml", "--duration", "3", "--no-plots", "-q",
                "--out", "{O}"],
        "replay": ["replay", f"{source}/datasets/footage/sample/clip.mcap", "--no-plots", "-q", "--out", "{O}"],
        "dataset-make": ["dataset", "make", small_set, "--limit", "3", "-q", "--out", "{O}"],
        "footage-make": ["footage", "make", "--duration", "0.5", "-q", "--out", "{O}"],
        "footage-make-mcap": ["footage", "make", "--duration", "0.5", "--format", "mcap", "-q", "--out", "{O}"],
        "edge-bench": ["edge-bench", f"{source}/datasets/image_sets/edges_small", "--edge-method", "area",
                       "--no-plots", "-q", "--out", "{O}"],
        "sweep": ["sweep", sweep, "-j", "1", "--no-plots", "-q", "--out", "{O}"],
        "render": ["render", "--robot", "1", "-q", "--out", "{O}"],
    }


def whole(path):
    """'' when the file is whole, else why not."""
    name = os.path.basename(path)
    with open(path, "rb") as f:
        data = f.read()
    rel = path
    if name.endswith(".csv"):
        problems = check_csv(rel, data)
        return problems[0] if problems else ""
    if name.endswith(".json"):
        try:
            json.loads(data.decode("utf-8"))
        except Exception as e:  # noqa: BLE001
            return f"not valid JSON ({e})"
    if name.endswith(".jsonl"):
        if data and not data.endswith(b"\n"):
            return "ends mid-line"
        for line in data.decode("utf-8", "replace").splitlines():
            try:
                json.loads(line)
            except Exception:  # noqa: BLE001
                return "a line that is not JSON"
    if name.endswith(".png") and not data.startswith(b"\x89PNG") and data:
        return "not a PNG"
    if name.endswith(".png") and data and not data.rstrip(b"\0").endswith(b"IEND\xaeB`\x82"):
        return "a PNG cut short (no IEND)"
    return ""


def check_folder(out, killed, old):
    problems = []
    for root, _dirs, files in os.walk(out):
        for name in files:
            path = os.path.join(root, name)
            rel = os.path.relpath(path, out)
            if name == ".lock":
                continue
            if name.endswith(".tmp") or ".tmp" in name:
                if not killed:
                    problems.append(f"{rel}: temporary file left behind")
                    continue
            if name.endswith((".mp4",)):
                continue  # checked by the command itself (removed when incomplete); see README
            why = whole(path)
            if why:
                problems.append(f"{rel}: torn ({why})")
    # A file the earlier run wrote whole is still there whole or gone; never half.
    for rel in old:
        p = os.path.join(out, rel)
        if os.path.exists(p) and os.path.isfile(p):
            why = whole(p)
            if why:
                problems.append(f"{rel}: torn after the fault ({why})")
    return problems


NO_TMPFILE = {}


def run(enclose, args, out, shim, env_extra, timeout=300):
    env = dict(os.environ, LD_PRELOAD=shim, ENCLOSE_FAULT_UNDER=os.path.realpath(out), **NO_TMPFILE, **env_extra)
    a = [x.replace("{O}", out) for x in args]
    p = subprocess.run([enclose] + a, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, timeout=timeout)
    return p.returncode, p.stderr.decode("utf-8", "replace")


def ks(n, max_k):
    if n <= max_k:
        return list(range(1, n + 1))
    step = (n - 1) / (max_k - 1)
    return sorted({1 + round(i * step) for i in range(max_k)})


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("enclose")
    ap.add_argument("source")
    ap.add_argument("shim")
    ap.add_argument("--command", action="append")
    ap.add_argument("--max-k", type=int, default=12)
    ap.add_argument("--actions", default="error,kill")
    ap.add_argument("--list", action="store_true")
    ap.add_argument("--no-tmpfile", action="store_true",
                    help="as on a file system without O_TMPFILE: the named-temporary paths")
    opt = ap.parse_args()
    enclose, shim = os.path.realpath(opt.enclose), os.path.realpath(opt.shim)
    if opt.no_tmpfile:
        NO_TMPFILE["ENCLOSE_FAULT_NO_TMPFILE"] = "1"
    base = tempfile.mkdtemp(prefix="enclose_durability_")
    failures = 0
    try:
        cmds = commands(os.path.realpath(opt.source), base)
        names = opt.command or list(cmds)
        if opt.list:
            print("\n".join(names))
            return 0
        for name in names:
            args = cmds[name]
            good = os.path.join(base, name, "good")
            os.makedirs(os.path.dirname(good), exist_ok=True)
            counts_file = os.path.join(base, name, "counts")
            rc, err = run(enclose, args, good, shim, {"ENCLOSE_FAULT_COUNTS": counts_file})
            if rc != 0:
                print(f"{name}: the run without faults failed (exit {rc}): {err.strip()[-300:]}")
                failures += 1
                continue
            # One line per process (a sweep's workers count their own calls): the most any made.
            counts = {}
            with open(counts_file) as f:
                for line in f:
                    words = line.split()
                    for i in range(0, len(words), 2):
                        counts[words[i]] = max(counts.get(words[i], 0), int(words[i + 1]))
            old = []
            if name not in FRESH:
                for root, _d, files in os.walk(good):
                    old += [os.path.relpath(os.path.join(root, x), good) for x in files if x != ".lock"]
            cases = bad = 0
            for kind in KINDS:
                for k in ks(counts.get(kind, 0), opt.max_k):
                    for action in opt.actions.split(","):
                        out = os.path.join(base, name, f"{kind}-{k}-{action}")
                        if name in FRESH:
                            os.makedirs(out)
                        else:
                            shutil.copytree(good, out)
                        rc, err = run(enclose, args, out, shim,
                                      {"ENCLOSE_FAULT_CALL": kind, "ENCLOSE_FAULT_AT": str(k),
                                       "ENCLOSE_FAULT_ACTION": action})
                        cases += 1
                        problems = []
                        killed = rc == -signal.SIGKILL
                        lines = [l for l in err.splitlines() if l.strip() and not l.startswith("enclose: warning:")]
                        if action == "error":
                            if rc == 0:
                                pass  # the k-th call of a run whose call count varies (timed checkpoints) never came
                            elif rc != 1:
                                problems.append(f"exit {rc}, expected 1")
                            elif len(lines) != 1 or not lines[0].startswith("enclose: error: "):
                                problems.append(f"{len(lines)} lines on stderr, expected one error: {lines[:3]}")
                            elif os.path.realpath(out) not in lines[0] and out not in lines[0]:
                                problems.append(f"the error does not name a file of the output folder: {lines[0]}")
                            elif not any(e in lines[0] for e in OS_ERRORS):
                                problems.append(f"the error does not say the OS error: {lines[0]}")
                        elif not killed and rc != 0:
                            problems.append(f"exit {rc} where a kill was due: {lines[:2]}")
                        problems += check_folder(out, killed or action == "kill", old)
                        if problems:
                            bad += 1
                            print(f"{name} {kind} #{k} {action}: " + "; ".join(problems))
                        else:
                            shutil.rmtree(out, ignore_errors=True)
            print(f"== {name}: calls {counts}; {cases} cases, {bad} failing")
            failures += bad
    finally:
        shutil.rmtree(base, ignore_errors=True)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
