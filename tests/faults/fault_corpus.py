#!/usr/bin/env python3
"""The fault corpus: bad inputs and faults through the real CLI, every subcommand.

Each case runs `enclose` as a child process and must end one of two ways: it runs
correctly (exit 0, or the exit code the case documents), or it ends with a one-line
message on stderr that names the file or option at fault, with a documented exit code
(README: 1 runtime, 2 usage or input, 3 strict check failed, 130/143 interrupted).
Always: no sanitizer report, no hang (a time limit per case), and every output file
whole (CSV rows complete with the header's column count, JSON and JSONL parseable, no
temporary or lock file left) with nothing stale from another run beside it.

Usage: fault_corpus.py ENCLOSE SOURCE_DIR [--kind KIND ...] [--list] [--report FILE]
Prints one line per failing case and a count by input kind; exits 1 if any case fails.
"""
import argparse
import csv
import io
import json
import os
import resource
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time

DOCUMENTED_EXIT_CODES = {0, 1, 2, 3, 130, 143}
SANITIZER_MARKS = ("runtime error:", "AddressSanitizer", "LeakSanitizer", "UndefinedBehaviorSanitizer")
STALE_MARK = "STALE-FROM-ANOTHER-RUN"


class Case:
    """One input or fault. `args` may use {W} (the case's work folder) and {S} (the source)."""

    def __init__(self, kind, name, args, expect_rc, names=(), setup=None, out="out", stale=(), signal_after=None,
                 file_limit=None, timeout=120, warn=None, check=None):
        self.kind, self.name, self.args = kind, name, args
        self.expect_rc = set(expect_rc) if isinstance(expect_rc, (set, list, tuple)) else {expect_rc}
        self.names = names            # substrings the error line must hold (file or option)
        self.setup = setup            # setup(work) -> None: writes the case's input files
        self.out = out                # output folder (relative to work) whose files are checked
        self.stale = stale            # files planted in out before the run; none may survive as planted
        self.signal_after = signal_after  # (signal, path that must exist first, extra seconds)
        self.file_limit = file_limit  # bytes: RLIMIT_FSIZE, so a write past it fails like a full disk
        self.timeout, self.warn, self.check = timeout, warn, check


def write(path, text, mode="w"):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, mode) as f:
        f.write(text)


def read(path, mode="r"):
    with open(path, mode) as f:
        return f.read()


# ---------------------------------------------------------------- output checks

def check_outputs(out_dir, case, killed=False):
    problems = []
    if not os.path.isdir(out_dir):
        return problems
    for root, _dirs, files in os.walk(out_dir):
        for name in files:
            path = os.path.join(root, name)
            rel = os.path.relpath(path, out_dir)
            if name == ".lock" and not killed:
                problems.append(f"{rel}: lock left behind")  # after SIGKILL it is stale, taken over next time
            if ".tmp" in name or name.endswith(".partial.png"):
                problems.append(f"{rel}: temporary file left behind")
            try:
                data = read(path, "rb")
            except OSError as e:
                problems.append(f"{rel}: unreadable ({e})")
                continue
            if STALE_MARK.encode() in data:
                problems.append(f"{rel}: a file planted by another run survived")
            if name.endswith(".csv"):
                problems += check_csv(rel, data)
            elif name.endswith(".json"):
                try:
                    json.loads(data.decode("utf-8"))
                except Exception as e:  # noqa: BLE001 - any failure is the finding
                    problems.append(f"{rel}: not valid JSON ({e})")
            elif name.endswith(".jsonl"):
                if data and not data.endswith(b"\n"):
                    problems.append(f"{rel}: ends mid-line")
                for k, line in enumerate(data.decode("utf-8", "replace").splitlines()):
                    try:
                        json.loads(line)
                    except Exception:  # noqa: BLE001
                        problems.append(f"{rel}:{k + 1}: not valid JSON")
                        break
    for s in case.stale:
        p = os.path.join(out_dir, s)
        if os.path.isfile(p) and STALE_MARK.encode() in read(p, "rb"):
            problems.append(f"{s}: stale file from another run survived")
    return problems


def check_csv(rel, data):
    if not data:
        return [f"{rel}: empty (no header)"]
    if not data.endswith(b"\n"):
        return [f"{rel}: ends mid-row"]
    if b"\0" in data:
        return [f"{rel}: holds NUL bytes"]
    rows = list(csv.reader(io.StringIO(data.decode("utf-8", "replace"))))
    width = len(rows[0])
    for k, row in enumerate(rows[1:], start=2):
        if len(row) != width:
            return [f"{rel}:{k}: {len(row)} columns, the header has {width}"]
    return []


def run_case(enclose, source, case, base_work):
    work = os.path.join(base_work, f"{case.kind}-{case.name}")
    os.makedirs(work, exist_ok=True)
    if case.setup:
        case.setup(work)
    out_dir = os.path.join(work, case.out) if case.out else None
    if out_dir and case.stale:
        for s in case.stale:
            write(os.path.join(out_dir, s), STALE_MARK + "\n")
    args = [a.replace("{W}", work).replace("{S}", source) for a in case.args]

    def limits():
        if case.file_limit:
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails with EFBIG
            resource.setrlimit(resource.RLIMIT_FSIZE, (case.file_limit, case.file_limit))

    env = dict(os.environ)
    t0 = time.monotonic()
    # Its own process group: signals under test go to the command alone (as `kill PID`
    # would), while a hang is cleared with everything the command started.
    proc = subprocess.Popen([enclose] + args, cwd=work, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            preexec_fn=limits, env=env, start_new_session=True)
    problems = []
    if case.signal_after:
        sig, wait_for, extra = case.signal_after
        target = os.path.join(work, wait_for)
        while time.monotonic() - t0 < case.timeout and proc.poll() is None:
            if os.path.exists(target) and os.path.getsize(target) > 0:
                break
            time.sleep(0.05)
        time.sleep(extra)
        if proc.poll() is None:
            proc.send_signal(sig)
        else:
            problems.append("finished before the signal could be sent")
    try:
        stdout, stderr = proc.communicate(timeout=max(1, case.timeout - (time.monotonic() - t0)))
    except subprocess.TimeoutExpired:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.communicate()
        return [f"hang: still running after {case.timeout} s"], None, ""
    rc = proc.returncode
    err = stderr.decode("utf-8", "replace")
    if rc < 0 and case.signal_after and -rc == signal.SIGKILL:
        rc = None  # a kill has no exit code to check; the files still must be whole
    elif rc not in DOCUMENTED_EXIT_CODES:
        problems.append(f"exit {rc}: not a documented exit code")
    if rc is not None and rc not in case.expect_rc:
        problems.append(f"exit {rc}, expected {sorted(case.expect_rc)}")
    for mark in SANITIZER_MARKS:
        if mark in err:
            problems.append(f"sanitizer report ({mark})")
    lines = [l for l in err.replace("\r", "\n").split("\n") if l.strip()]
    errors = [l for l in lines if not l.startswith("enclose: warning:") and not l.lstrip().startswith("runs ")]
    if rc in (1, 2, 3) and rc != 3:
        if len(errors) != 1:
            problems.append(f"{len(errors)} lines on stderr, expected one: {errors[:3]}")
        elif not errors[0].startswith("enclose: error: "):
            problems.append(f"stderr is not an 'enclose: error:' line: {errors[0][:120]}")
        else:
            for n in case.names:
                if n.replace("{W}", work).replace("{S}", source) not in errors[0]:
                    problems.append(f"message does not name '{n}': {errors[0][:200]}")
    if rc == 0 and errors and not case.signal_after:
        problems.append(f"exit 0 with errors on stderr: {errors[:2]}")
    if case.warn and case.warn not in err:
        problems.append(f"no warning containing '{case.warn}'")
    if out_dir:
        problems += check_outputs(out_dir, case, killed=rc is None)
    if case.check:
        problems += case.check(work, rc, stdout.decode("utf-8", "replace"), err) or []
    return problems, rc, (errors[0] if errors else "")


# ---------------------------------------------------------------- a truncated video
# OpenCV writes the MP4 index (moov) after the frames, so a file cut short has no index
# and does not open at all. A recorder that writes the index first ("faststart") leaves a
# file that opens, announces every frame and ends early: made here by moving the index
# to the front (ISO/IEC 14496-12: each chunk offset in stco grows by the index's size).

def mp4_boxes(data, start=0, end=None):
    end = len(data) if end is None else end
    i = start
    while i + 8 <= end:
        size, kind = struct.unpack(">I4s", data[i:i + 8])
        header = 8
        if size == 1:
            size = struct.unpack(">Q", data[i + 8:i + 16])[0]; header = 16
        elif size == 0:
            size = end - i
        yield kind, i, size, header
        i += size
def faststart(data):
    top = {k: (o, s) for k, o, s, h in mp4_boxes(data)}
    mo, ms = top[b"moov"]
    moov = bytearray(data[mo:mo + ms])
    def patch(buf, start, end):
        for kind, o, s, h in mp4_boxes(buf, start, end):
            if kind in (b"trak", b"mdia", b"minf", b"stbl"):
                patch(buf, o + h, o + s)
            elif kind == b"stco":
                n = struct.unpack(">I", buf[o + 12:o + 16])[0]
                for k in range(n):
                    p = o + 16 + 4 * k
                    buf[p:p + 4] = struct.pack(">I", struct.unpack(">I", buf[p:p + 4])[0] + ms)
    patch(moov, 8, len(moov))
    rest = b"".join(data[o:o + s] for k, (o, s) in sorted(top.items(), key=lambda kv: kv[1][0]) if k not in (b"ftyp", b"moov"))
    fo, fs_ = top[b"ftyp"]
    assert fo == 0
    return data[:fs_] + bytes(moov) + rest


ENCLOSE = None


def truncated_faststart_clip(work):
    subprocess.run([ENCLOSE, "footage", "make", "--out", f"{work}/src", "--duration", "4"], check=True,
                   stdout=subprocess.DEVNULL)
    whole = faststart(read(f"{work}/src/clip.mp4", "rb"))
    write(f"{work}/cut.mp4", whole[: len(whole) // 2], "wb")


# ---------------------------------------------------------------- the cases

def cases(source):
    S = source
    scen = f"{S}/datasets/scenarios/paper_matlab.yaml"
    vision_scen = f"{S}/datasets/scenarios/paper_gazebo_vision.yaml"
    spec = f"{S}/datasets/image_sets/edges_small.yaml"
    images = f"{S}/datasets/image_sets/edges_small"
    foot = f"{S}/datasets/footage/sample"
    calib = f"{foot}/camera.yaml"
    tele = f"{foot}/telemetry.csv"
    clip = f"{foot}/clip.mp4"
    sweep = f"{S}/datasets/sweeps/sampling_rate.yaml"
    C = []

    # --- options: every number option of every subcommand, each kind of bad value.
    bad_numbers = ["-1", "0", "nan", "inf", "1e999", "0.1junk", "", "abc"]
    number_options = [
        (["run", scen, "--out", "{W}/out"], "--duration", {"-1", "0", "nan", "inf", "1e999", "0.1junk", "", "abc"}),
        (["run", scen, "--out", "{W}/out"], "--rtol", set(bad_numbers)),
        (["run", scen, "--out", "{W}/out"], "--seed", {"-1", "nan", "0.1junk", "", "abc"}),
        (["run", scen, "--out", "{W}/out"], "--bench", {"-1", "0", "nan", "0.1junk", "", "abc"}),
        (["render", scen, "--out", "{W}/out"], "--time", {"-1", "nan", "inf", "1e999", "0.1junk", "", "abc"}),
        (["render", scen, "--out", "{W}/out"], "--robot", {"-2", "nan", "0.1junk", "", "abc", "99999"}),
        (["dataset", "make", spec, "--out", "{W}/out"], "--limit", {"-1", "0", "nan", "0.1junk", "", "abc"}),
        (["edge-bench", images, "--out", "{W}/out"], "--target-radius", set(bad_numbers)),
        (["footage", "make", "--out", "{W}/out"], "--duration", set(bad_numbers)),
        (["footage", "make", "--out", "{W}/out"], "--fps", set(bad_numbers) | {"1e9"}),
        (["footage", "make", "--out", "{W}/out"], "--robot", {"-1", "0", "nan", "0.1junk", "", "abc"}),
        (["replay", clip, "--calib", calib, "--out", "{W}/out"], "--fps", set(bad_numbers)),
        (["replay", clip, "--calib", calib, "--out", "{W}/out"], "--target-radius", set(bad_numbers)),
        (["replay", clip, "--calib", calib, "--out", "{W}/out"], "--target-height", set(bad_numbers)),
        (["replay", clip, "--calib", calib, "--out", "{W}/out"], "--tag-size", set(bad_numbers)),
        (["replay", clip, "--calib", calib, "--out", "{W}/out"], "--tag-height", {"-1", "nan", "inf", "0.1junk", ""}),
        (["replay", clip, "--calib", calib, "--out", "{W}/out", "--controller", scen], "--robot",
         {"-1", "0", "nan", "0.1junk", "", "99"}),
        (["sweep", sweep, "--out", "{W}/out"], "--jobs", {"-1", "0", "nan", "0.1junk", ""}),
        (["sweep", sweep, "--out", "{W}/out"], "--max-parallel", {"-1", "nan", "0.1junk", ""}),
        (["sweep", sweep, "--out", "{W}/out", "--backend", "slurm"], "--wait-timeout",
         {"-1", "0", "nan", "inf", "0.1junk", ""}),
    ]
    for base, option, values in number_options:
        for v in sorted(values):
            label = {"": "empty", "-1": "neg", "-2": "neg2", "0": "zero", "0.1junk": "junk", "1e999": "overflow",
                     "1e9": "huge"}.get(v, v)
            C.append(Case("options", f"{base[0]}{option}={label}", base + [option, v], 2, names=[option], out=None))
    for base, option, value in [
        (["edge-bench", images, "--out", "{W}/out"], "--edge-method", "sobel"),
        (["edge-bench", images, "--out", "{W}/out"], "--predict-from", "7"),
        (["edge-bench", images, "--out", "{W}/out"], "--target-tags", "1,x"),
        (["replay", clip, "--calib", calib, "--out", "{W}/out"], "--edge-method", "sobel"),
        (["replay", clip, "--calib", calib, "--out", "{W}/out"], "--target-tags", "-3"),
        (["render", scen, "--out", "{W}/out"], "--antialiasing", "ssaa"),
        (["render", scen, "--out", "{W}/out"], "--backend", "vulkan"),
        (["run", scen, "--out", "{W}/out"], "--mode", "euler"),
        (["run", scen, "--out", "{W}/out"], "--set", "nokey"),
        (["run", scen, "--out", "{W}/out"], "--set", "robots.list.9.pose=[1,2,0]"),
        (["run", scen, "--out", "{W}/out"], "--set", "simulation.rtol=abc"),
        (["sweep", sweep, "--out", "{W}/out"], "--backend", "kubernetes"),
    ]:
        C.append(Case("options", f"{base[0]}{option}={value}", base + [option, value], 2,
                      names=[option.lstrip("-") if option == "--set" else option], out=None))
    C.append(Case("options", "no-subcommand", [], 2, out=None))
    C.append(Case("options", "unknown-subcommand", ["fly"], 2, names=["fly"], out=None))
    C.append(Case("options", "replay-robot-without-controller", ["replay", clip, "--calib", calib, "--robot", "2",
                                                                 "--out", "{W}/out"], 2, names=["--robot"], out=None))
    C.append(Case("options", "version", ["--version"], 0, out=None,
                  check=lambda w, rc, so, se: [] if so.startswith("enclose ") else ["--version printed " + so[:40]]))

    # --- scenario files: structure, encoding, and a bad value at every key path.
    def scenario_text(t):
        return lambda w: write(f"{w}/s.yaml", t)

    # No --duration here: an option would override the file's value under test. The
    # scenario's own duration is cut to 0.2 s instead.
    run_args = ["run", "{W}/s.yaml", "--out", "{W}/out", "-q", "--no-plots"]
    structural = {
        "empty": "",
        "only-comment": "# nothing\n",
        "scalar": "42\n",
        "list": "- a\n- b\n",
        "binary": "\x00\x01\x02garbage\xff",
        "not-yaml": "name: [unclosed\n",
        "tabs": "name:\tx\n\trobots: 1\n",
        "duplicate-key": read(scen) + "duration: 5\n",
        "duplicate-nested": read(scen).replace("simulation:\n", "simulation:\n  mode: sampled\n  mode: continuous\n", 1),
        "alias-bomb": "name: x\ndescription: &a [" + ",".join(["lol"] * 9) + "]\n" +
                      "".join(f"k{i}: &{chr(98 + i)} [" + ",".join([f"*{chr(97 + i)}"] * 9) + "]\n" for i in range(6)),
        "alias-in-value": read(scen).replace("name: ", "x_anchor: &v [1,2,3]\nname: ", 1).replace("duration: 60", "duration: *v"),
        "deep-nesting": "name: " + "[" * 5000 + "]" * 5000 + "\n",
        "huge-number": read(scen).replace("duration: 60", "duration: 1e400"),
        "huge-radius": read(scen).replace("radius: 1.0", "radius: 1e400"),
        "unknown-key": read(scen) + "colour: blue\n",
        "non-utf8-name": read(scen).replace("name: paper_matlab", "name: paper_\xe9", 1),
    }
    for name, text in structural.items():
        mode = "w"
        data = text
        if name in ("binary", "non-utf8-name"):
            data = text.encode("latin-1")
            mode = "wb"
        C.append(Case("scenario", name, run_args, 2, names=["{W}/s.yaml"],
                      setup=(lambda d, m: (lambda w: write(f"{w}/s.yaml", d, m)))(data, mode)))
    C.append(Case("scenario", "folder-as-file", ["run", S + "/datasets/scenarios", "--out", "{W}/out"], 2,
                  names=["scenarios", "folder"]))
    C.append(Case("scenario", "missing-file", ["run", "{W}/nope.yaml", "--out", "{W}/out"], 2, names=["nope.yaml"]))
    C.append(Case("scenario", "unreadable", run_args, 2, names=["s.yaml"],
                  setup=lambda w: (write(f"{w}/s.yaml", "name: x\n"), os.chmod(f"{w}/s.yaml", 0)) if os.getuid() != 0
                  else write(f"{w}/s.yaml", "name: x\nrobots: 3\n")))
    base_text = read(scen).replace("duration: 60", "duration: 0.2")
    # A bad value at each key the scenario sets, by text replacement of its line.
    value_mutations = [
        ("duration: 0.2", ["duration: -5", "duration: nan", "duration: .inf", "duration: abc", "duration: [1]"]),
        ("radius: 1.0", ["radius: -1", "radius: 0", "radius: 1e9", "radius: x"]),
        ("k1: 2", ["k1: -2", "k1: nan", "k1: {}", "k1: 1e308*10"]),
        ("pose: [6, -1, -pi]", ["pose: [6, -1]", "pose: [6, -1, nan]", "pose: [0, 0, 0]", "pose: 6", "pose: [a, b, c]"]),
        ("beta: {min: 7 deg", ["beta: {min: -7 deg", "beta: {min: 90 deg", "beta: {min: x"]),
        ("rtol: 1.0e-7", ["rtol: 0", "rtol: -1", "rtol: 2", "rtol: nan"]),
        ("control_rate: 30", ["control_rate: 0", "control_rate: -30", "control_rate: 1e12", "control_rate: 30.5x"]),
        ("mode: continuous", ["mode: euler", "mode: 3", "mode: [continuous]"]),
        ("source: ideal", ["source: lidar", "source: ''"]),
    ]
    for anchor, replacements in value_mutations:
        if anchor not in base_text:
            continue
        for k, rep in enumerate(replacements):
            text = base_text.replace(anchor, rep, 1)
            # Every one is refused (it accepted "0 or 2" until round 3; a control rate of 1e12 Hz
            # then ran a sampled run that never ended, now refused as beyond (0, 1e5) Hz).
            C.append(Case("scenario", f"{anchor.split(':')[0]}-{k}", run_args, 2, names=["{W}/s.yaml"],
                          setup=scenario_text(text)))
    # Vision scenarios: the camera block.
    vtext = read(vision_scen).replace("duration: 200", "duration: 0.2")
    for k, (anchor, rep) in enumerate([
            ("width: 640", "width: 100000"), ("hfov: 90 deg", "hfov: 90 deg, cx: 1e300"),
            ("hfov: 90 deg", "fx: 320, cx: 1e300"), ("hfov: 90 deg", "hfov: 90 deg, distortion: [-0.9, 0, 0, 0, 0]"),
            ("hfov: 90 deg", "hfov: 200 deg"), ("hfov: 90 deg", "fx: -5"),
            ("hfov: 90 deg", "calibration: /nonexistent/c.yaml"), ("width: 640", "width: 640.5")]):
        if anchor in vtext:
            text = vtext.replace(anchor, rep, 1)
            C.append(Case("scenario", f"vision-camera-{k}", run_args + ["--no-video"], 2, names=["{W}/s.yaml"],
                          setup=scenario_text(text)))

    # --- image-set specs (dataset make).
    stext = read(spec)
    dm = ["dataset", "make", "{W}/spec.yaml", "--out", "{W}/out"]
    for k, (anchor, rep) in enumerate([
            ("seed: 7", "seed: -7"), ("seed: 7", "seed: abc"), ("target_radius: 1.0", "target_radius: -1"),
            ("width: 640", "width: 100000"), ("hfov: 90 deg", "hfov: 0"), ("count: 2}", "count: 0}"),
            ("count: 2}", "count: 1e9}"), ("distance: [2.2", "distance: [-2.2"), ("distance: [2.2", "distance: [nan"),
            ("noise: [0, 0.02]", "noise: [0, 5]"), ("lighting: [dim, backlit]", "lighting: [disco]"),
            ("name: edges_small", "name: edges_small\nname: again"), ("groups:", "groups: 5\nx_groups:")]):
        text = stext.replace(anchor, rep, 1)
        C.append(Case("dataset-spec", f"spec-{k}", dm, 2, names=["{W}/spec.yaml"],
                      setup=(lambda t: lambda w: write(f"{w}/spec.yaml", t))(text), timeout=180))
    big = ("name: big\ncamera: {width: 64, height: 48, hfov: 90 deg}\ngroups:\n"
           "  - {name: d, distance: [" + ", ".join(str(3 + 0.01 * i) for i in range(1000)) + "], noise: [" +
           ", ".join(str(0.0001 * i) for i in range(100)) + "], count: 10000}\n")
    C.append(Case("dataset-spec", "1e9-images-with-limit", dm + ["--limit", "2"], 0, timeout=60,
                  setup=lambda w: write(f"{w}/spec.yaml", big),
                  check=lambda w, rc, so, se: [] if len(os.listdir(f"{w}/out/images")) == 2 else ["not 2 images"]))
    C.append(Case("dataset-spec", "1e9-images-refused", dm, 2, names=["{W}/spec.yaml", "--limit"], timeout=60,
                  setup=lambda w: write(f"{w}/spec.yaml", big)))
    C.append(Case("dataset-spec", "stale-images-removed", dm + ["--limit", "1"], 0, stale=["images/000007.png"],
                  setup=lambda w: write(f"{w}/spec.yaml", stext),
                  check=lambda w, rc, so, se: [] if not os.path.exists(f"{w}/out/images/000007.png") else ["stale image kept"]))

    # --- labels.jsonl (edge-bench on a set from elsewhere).
    header = read(f"{images}/labels.jsonl").split("\n")[0]
    record = json.loads(read(f"{images}/labels.jsonl").split("\n")[1])
    record["file"] = os.path.join(images, record["file"])

    def labels(lines, raw_tail=""):
        def setup(w):
            os.makedirs(f"{w}/set", exist_ok=True)
            write(f"{w}/set/labels.jsonl", "\n".join(lines) + ("\n" if lines else "") + raw_tail)
        return setup

    def mutated(path, value, delete=False):
        r = json.loads(json.dumps(record))
        node = r
        for p in path[:-1]:
            node = node[p]
        if delete:
            del node[path[-1]]
        else:
            node[path[-1]] = value
        return json.dumps(r)

    eb = ["edge-bench", "{W}/set", "--out", "{W}/out", "--no-plots", "--edge-method", "area"]
    lab = "{W}/set/labels.jsonl"
    for name, lines, tail, rc in [
        ("garbage-one-line", ["this is not json"], "", 2),
        ("header-only", [header], "", 2),
        ("empty-file", [], "", 2),
        ("wrong-format", [json.dumps({"format": "other", "version": 1})], "", 2),
        ("format-number", [json.dumps({"format": 7, "version": 1})], "", 2),
        ("version-2", [header.replace('"version":1', '"version":2')], "", 2),
        ("malformed-last-line-complete", [header, json.dumps(record), "{\"file\": "], "", 2),
        ("partial-last-line", [header, json.dumps(record)], "{\"file\": \"images/0", 0),
        ("width-string", [header, mutated(["camera", "width"], "640")], "", 2),
        ("width-huge", [header, mutated(["camera", "width"], 100000)], "", 2),
        ("width-1e300", [header, mutated(["camera", "width"], 1e300)], "", 2),
        ("cx-1e300", [header, mutated(["camera", "cx"], 1e300)], "", 2),
        ("fx-negative", [header, mutated(["camera", "fx"], -5)], "", 2),
        ("distortion-short", [header, mutated(["camera", "distortion"], [0.1])], "", 2),
        # Accepted: a lens fitted by calibration often folds past its calibrated field, so only
        # the renderer, which must warp the whole view, refuses a fold (camera_model_problem).
        ("distortion-k1-fold", [header, mutated(["camera", "distortion"], [-0.9, 0, 0, 0, 0])], "", 0),
        ("missing-camera", [header, mutated(["camera"], None, delete=True)], "", 2),
        ("missing-truth", [header, mutated(["truth"], None, delete=True)], "", 2),
        ("present-string", [header, mutated(["truth", "target_present"], "yes")], "", 2),
        ("tag-without-id", [header, mutated(["truth", "tags"], [{"object_id": -1}])], "", 2),
        ("tags-not-list", [header, mutated(["truth", "tags"], 5)], "", 2),
        ("occluders-strings", [header, mutated(["truth", "occluding_robots"], ["a"])], "", 2),
        ("target-radius-negative", [header, json.dumps({**record, "objects": [{**record["objects"][0], "radius": -1}]})],
         "", 2),
        ("target-no-tags", [header, json.dumps({**record, "objects": [{**record["objects"][0], "tag_ids": []}]})], "", 2),
        ("target-rim-reflectance-1.5",
         [header, json.dumps({**record, "objects": [{**record["objects"][0], "rim_reflectance": 1.5}]})], "", 2),
        ("target-rim-reflectance-string",
         [header, json.dumps({**record, "objects": [{**record["objects"][0], "rim_reflectance": "shiny"}]})], "", 2),
        ("line-not-unit", [header, mutated(["truth", "left", "line_px"], [3, 0, 1])], "", 2),
        ("group-number", [header, mutated(["group"], 5)], "", 2),
        ("params-list", [header, mutated(["params"], [1, 2])], "", 2),
        ("image-missing", [header, mutated(["file"], "nope.png")], "", 2),
        ("image-wrong-size", [header, mutated(["camera", "width"], 320)], "", 2),
        ("record-is-list", [header, "[1, 2, 3]"], "", 2),
    ]:
        C.append(Case("labels", name, eb, rc, names=[lab] if rc != 0 else [], setup=labels(lines, tail),
                      warn="partial last line" if name == "partial-last-line" else None))
    C.append(Case("labels", "non-utf8", eb, 2, names=[lab],
                  setup=lambda w: (os.makedirs(f"{w}/set", exist_ok=True),
                                   write(f"{w}/set/labels.jsonl", (header + "\n").encode() + b'{"file": "\xff"}\n', "wb"))))
    C.append(Case("labels", "not-a-folder", ["edge-bench", "{W}/nothing", "--out", "{W}/out"], 2, names=["nothing"]))
    C.append(Case("labels", "stale-results-removed", eb, 0, stale=["error_vs_noise.png"],
                  setup=labels([header, json.dumps(record)])))

    # --- calibration files (replay --calib).
    ros = read(calib)
    rp = ["replay", clip, "--calib", "{W}/c.yaml", "--telemetry", tele, "--out", "{W}/out", "--no-video"]
    cal_cases = {
        "empty": "",
        "not-yaml": "image_width: [640\n",
        "scalar": "42\n",
        "missing-width": ros.replace("image_width: 640\n", ""),
        "width-huge": ros.replace("image_width: 640", "image_width: 100000"),
        "width-float": ros.replace("image_width: 640", "image_width: 640.5"),
        "width-string": ros.replace("image_width: 640", "image_width: wide"),
        "rows-huge": ros.replace("rows: 3\n  cols: 3\n  data: [", "rows: 100000\n  cols: 100000\n  data: [", 1),
        "data-short": ros.replace("cols: 3\n  data: [", "cols: 3\n  data: [1, ", 1).split("\ndistortion_model")[0] +
                      "\n",
        "rational": ros.replace("plumb_bob", "rational_polynomial"),
        "equidistant": ros.replace("plumb_bob", "equidistant"),
        "duplicate": ros + "image_width: 320\n",
        "non-utf8": ros.replace("camera_name: ", "camera_name: \udcff", 1),
        "opencv-fisheye": ("%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ndistortion_model: fisheye\n"
                           "camera_matrix: !!opencv-matrix\n  rows: 3\n  cols: 3\n  dt: d\n"
                           "  data: [320, 0, 319.5, 0, 320, 239.5, 0, 0, 1]\n"),
        "opencv-huge": ("%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n"
                        "  rows: 100000\n  cols: 100000\n  dt: d\n  data: [320, 0, 319.5]\n"),
        "opencv-garbage": "%YAML:1.0\n---\n: : :\n",
        "xml-garbage": "<?xml version=\"1.0\"?>\n<opencv_storage><image_width>abc",
        "xml-crasher": "<?xml versioN=\n",
        "size-mismatch": ros.replace("image_width: 640", "image_width: 800"),
        "principal-outside": ros.replace("321.30000000000001", "1e300", 1),
        "principal-negative": ros.replace("321.30000000000001", "-40", 1),
    }
    for name, text in cal_cases.items():
        data = text.encode("utf-8", "surrogateescape")
        C.append(Case("calibration", name, rp, 2, names=["{W}/c.yaml"],
                      setup=(lambda d: lambda w: write(f"{w}/c.yaml", d, "wb"))(data)))
    C.append(Case("calibration", "folder", ["replay", clip, "--calib", foot, "--out", "{W}/out"], 2, names=[foot]))

    # --- telemetry, times and neighbour files (replay).
    ttext = read(tele)
    tp = ["replay", clip, "--calib", calib, "--telemetry", "{W}/t.csv", "--out", "{W}/out", "--no-video"]
    for name, text in {
        "empty": "", "header-only": "time,pan,tilt,heading,x,y\n", "missing-pan": "time,heading\n0,0\n",
        "junk-number": ttext.replace("\n0.03333333333,", "\n0.03333333333junk,", 1),
        "nan": ttext.replace("\n0.03333333333,", "\nnan,", 1),
        "decreasing": ttext.replace("\n0.03333333333,", "\n-1,", 1),
        "short-row": ttext + "5\n", "x-without-y": "time,pan,heading,x\n0,0,0,1\n",
        "binary": "\x00\x01\x02",
    }.items():
        C.append(Case("telemetry", name, tp, 2, names=["{W}/t.csv"],
                      setup=(lambda t: lambda w: write(f"{w}/t.csv", t))(text)))

    def image_folder(w, count, name_of=lambda k: f"{k + 1}.png", odd_size_at=None):
        # Frames decoded from the sample clip by enclose itself would need a tool; a PNG
        # folder is made from the labelled set's images instead (640x480 grey).
        os.makedirs(f"{w}/frames", exist_ok=True)
        src = sorted(f for f in os.listdir(f"{images}/images") if f.endswith(".png"))
        for k in range(count):
            shutil.copy(f"{images}/images/{src[k % len(src)]}", f"{w}/frames/{name_of(k)}")
        if odd_size_at is not None:
            shutil.copy(f"{S}/tests/fuzz/seeds/calibration/opencv.yaml", f"{w}/frames/zz.png")

    fp = ["replay", "{W}/frames", "--calib", calib, "--out", "{W}/out", "--no-video"]
    C.append(Case("times", "junk-time", fp + ["--times", "{W}/times.txt"], 2, names=["{W}/times.txt"],
                  setup=lambda w: (image_folder(w, 3), write(f"{w}/times.txt", "0\n0.1junk\n0.2\n"))))
    C.append(Case("times", "decreasing", fp + ["--times", "{W}/times.txt"], 2, names=["{W}/times.txt"],
                  setup=lambda w: (image_folder(w, 3), write(f"{w}/times.txt", "0\n0.2\n0.1\n"))))
    C.append(Case("times", "count-mismatch", fp + ["--times", "{W}/times.txt"], 2, names=["{W}/times.txt"],
                  setup=lambda w: (image_folder(w, 3), write(f"{w}/times.txt", "0\n0.1\n"))))
    C.append(Case("times", "times-with-video", ["replay", clip, "--calib", calib, "--times", "{W}/times.txt",
                                                "--out", "{W}/out"], 2, names=["{W}/times.txt"],
                  setup=lambda w: write(f"{w}/times.txt", "0\n")))
    C.append(Case("times", "folder-needs-rate", fp, 2, names=["{W}/frames"], setup=lambda w: image_folder(w, 2)))

    def numbered_order(w, rc, so, se):
        m = read(f"{w}/out/measurements.csv").split("\n")[1:]
        times = [float(r.split(",")[0]) for r in m if r]
        return [] if times == sorted(times) and len(times) == 12 else [f"times {times}"]
    C.append(Case("footage", "numbered-folder", fp + ["--fps", "10"], 0, setup=lambda w: image_folder(w, 12),
                  check=numbered_order))
    C.append(Case("footage", "mixed-sizes", fp + ["--fps", "10"], 2, names=["zz.png"],
                  setup=lambda w: (image_folder(w, 2), shutil.copy(f"{S}/tools/plot_run.py", f"{w}/frames/zz.png"))))
    C.append(Case("footage", "empty-folder", fp + ["--fps", "10"], 2, names=["{W}/frames"],
                  setup=lambda w: os.makedirs(f"{w}/frames", exist_ok=True)))
    C.append(Case("footage", "garbage-mp4", ["replay", "{W}/v.mp4", "--calib", calib, "--out", "{W}/out"], 2,
                  names=["{W}/v.mp4"], setup=lambda w: write(f"{w}/v.mp4", os.urandom(20000), "wb")))
    C.append(Case("footage", "empty-mp4", ["replay", "{W}/v.mp4", "--calib", calib, "--out", "{W}/out"], 2,
                  names=["{W}/v.mp4"], setup=lambda w: write(f"{w}/v.mp4", b"", "wb")))
    # The sample clip keeps its index (moov) at the end: half of it does not open.
    C.append(Case("footage", "half-mp4", ["replay", "{W}/v.mp4", "--calib", calib, "--out", "{W}/out"], 2,
                  names=["{W}/v.mp4"],
                  setup=lambda w: write(f"{w}/v.mp4", read(clip, "rb")[: os.path.getsize(clip) // 2], "wb")))
    cut = ["replay", "{W}/cut.mp4", "--calib", "{W}/src/camera.yaml", "--telemetry", "{W}/src/telemetry.csv",
           "--out", "{W}/out", "--no-video"]
    C.append(Case("footage", "truncated-faststart-warns", cut, 0, setup=truncated_faststart_clip,
                  warn="frames the file announces",
                  check=lambda w, rc, so, se: [] if json.loads(read(f"{w}/out/summary.json"))["warnings"] else
                  ["no warning in summary.json"]))
    C.append(Case("footage", "truncated-faststart-strict", cut + ["--strict"], 3, setup=truncated_faststart_clip,
                  warn="frames the file announces"))
    C.append(Case("footage", "missing-video", ["replay", "{W}/none.mp4", "--calib", calib, "--out", "{W}/out"], 2,
                  names=["none.mp4"]))
    nb = ["replay", clip, "--calib", calib, "--telemetry", tele, "--controller", scen, "--robot", "1",
          "--neighbour", "{W}/n.csv", "--out", "{W}/out", "--no-video"]
    for name, text in {"bad-number": "time,phi,valid\n0,abc,1\n", "no-columns": "a,b\n1,2\n",
                       "decreasing": "time,phi,valid\n1,0,1\n0,0,1\n", "short-row": "time,phi,valid\n1\n"}.items():
        C.append(Case("neighbour", name, nb, 2, names=["{W}/n.csv"],
                      setup=(lambda t: lambda w: write(f"{w}/n.csv", t))(text)))

    # --- sweep specs.
    swtext = read(sweep)
    sw = ["sweep", "{W}/sw.yaml", "--out", "{W}/out", "-q", "--no-plots"]
    for k, text in enumerate([
            "", "name: x\n", swtext.replace("base: ../scenarios/paper_gazebo.yaml", "base: /nonexistent.yaml"),
            swtext.replace("[15, 20, 30, 45, 60, 90, 120]", "[]"), swtext.replace("[15, 20", "[-15, 20"),
            swtext.replace("simulation.control_rate", "simulation.no_such_key"), swtext + "name: again\n",
            swtext.replace("[1, 4]", "abc")]):
        C.append(Case("sweep-spec", f"spec-{k}", sw, 2, names=["{W}/sw.yaml"],
                      setup=(lambda t: lambda w: write(f"{w}/sw.yaml", t.replace("../scenarios", S + "/datasets/scenarios")))(text)))

    # --- output folders: missing parent, a file, a folder in use, a full disk.
    C.append(Case("output", "parent-missing", ["run", scen, "--out", "{W}/no/such/out"], 2, names=["--out"], out=None))
    C.append(Case("output", "out-is-a-file", ["run", scen, "--out", "{W}/f"], 2, names=["{W}/f"], out=None,
                  setup=lambda w: write(f"{w}/f", "x")))
    C.append(Case("output", "locked-by-live-process", ["run", scen, "--out", "{W}/out", "--duration", "0.5"], 2,
                  names=["in use", str(os.getpid())], out=None,
                  setup=lambda w: write(f"{w}/out/.lock", f"{os.getpid()} {os.uname().nodename}\n")))
    C.append(Case("output", "stale-lock-taken-over", ["run", scen, "--out", "{W}/out", "--duration", "0.5", "-q",
                                                      "--no-plots"], 0,
                  setup=lambda w: write(f"{w}/out/.lock", f"999999999 {os.uname().nodename}\n")))
    C.append(Case("output", "renderer-fails-midway",
                  ["run", vision_scen, "--out", "{W}/out", "--duration", "2", "-q", "--no-plots",
                   "--set", "measurement.faults=[{kind: renderer_error, robot: 2, from: 1.0, to: 2}]"], 1,
                  names=["robot 2", "renderer"]))
    run_stale = ["vision.csv", "video.mp4", "errors.png"]
    C.append(Case("output", "stale-run-files", ["run", scen, "--out", "{W}/out", "--duration", "0.5", "-q",
                                                "--no-plots"], 0, stale=run_stale))
    C.append(Case("output", "stale-commands-csv", ["replay", clip, "--calib", calib, "--telemetry", tele, "--out",
                                                   "{W}/out", "--no-video"], 0, stale=["commands.csv"]))
    for cmd, args in [
        ("run", ["run", scen, "--out", "{W}/out", "--duration", "30", "-q", "--no-plots"]),
        ("run-vision", ["run", vision_scen, "--out", "{W}/out", "--duration", "20", "-q", "--no-plots", "--no-video"]),
        ("replay", ["replay", clip, "--calib", calib, "--telemetry", tele, "--out", "{W}/out"]),
        ("footage", ["footage", "make", "--out", "{W}/out", "--duration", "10"]),
        ("dataset", ["dataset", "make", spec, "--out", "{W}/out"]),
        ("edge-bench", ["edge-bench", images, "--out", "{W}/out", "--no-plots"]),
    ]:
        # footage make's mp4v clip is what outgrows the limit there; replay's annotated
        # video is H.264, smaller than its measurements.csv.
        video = cmd == "footage"
        C.append(Case("output", f"full-disk-{cmd}", args, 1,
                      names=["{W}/out/", "not written whole" if video else "File too large"],
                      file_limit=60_000, timeout=180))

    # --- signals, sent to a real child once its first output is on disk.
    long_cases = [
        # Long enough that the signal always comes first (an ideal run writes ~20000 rows/s).
        ("run", ["run", scen, "--out", "{W}/out", "--duration", "100000", "-q", "--no-plots"], "out/trajectory.csv"),
        ("run-vision", ["run", vision_scen, "--out", "{W}/out", "-q", "--no-plots"], "out/vision.csv"),
        ("replay", ["replay", clip, "--calib", calib, "--telemetry", tele, "--out", "{W}/out"], "out/measurements.csv"),
        ("footage", ["footage", "make", "--out", "{W}/out", "--duration", "60"], "out/telemetry.csv"),
        ("dataset", ["dataset", "make", "{W}/spec.yaml", "--out", "{W}/out", "--limit", "5000"], "out/labels.jsonl"),
        ("edge-bench", ["edge-bench", images, "--out", "{W}/out", "--no-plots"], None),
        ("sweep", ["sweep", f"{S}/datasets/sweeps/vision_noise_latency.yaml", "--out", "{W}/out", "-q", "--no-plots",
                   "-j", "2"], "out/runs/000000/config.yaml"),
    ]
    for cmd, args, first in long_cases:
        for sig, code in [(signal.SIGINT, 130), (signal.SIGTERM, 143), (signal.SIGKILL, None)]:
            if cmd == "edge-bench" and sig == signal.SIGKILL:
                continue
            wait = first or "out/.lock"
            check = summary_marked_interrupted if code and cmd not in ("footage", "dataset") else None
            if cmd == "sweep" and not code:
                check = no_orphaned_workers
            C.append(Case("signals", f"{cmd}-{sig.name}", args, {code} if code else set(), signal_after=(sig, wait, 0.5),
                          timeout=240, setup=lambda w: write(f"{w}/spec.yaml", big), check=check))
    return C


def no_orphaned_workers(work, rc, stdout, stderr):
    """After the sweep's parent is killed outright its workers must stop too."""
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        out = subprocess.run(["pgrep", "-f", work], capture_output=True, text=True).stdout.split()
        if not out:
            return []
        time.sleep(0.2)
    return [f"worker processes still running 30 s after the parent was killed: {out}"]


def summary_marked_interrupted(work, rc, stdout, stderr):
    sweep = os.path.join(work, "out", "sweep_summary.json")
    if os.path.exists(sweep):
        return [] if json.loads(read(sweep)).get("complete") is False else ["sweep_summary.json not marked incomplete"]
    p = os.path.join(work, "out", "summary.json")
    if not os.path.exists(p):
        return ["summary.json missing after the signal"]
    s = json.loads(read(p))
    if s.get("interrupted") is not True and s.get("status") != "interrupted":
        return ["summary.json not marked interrupted"]
    problems = []
    # An interrupted run's tail figures are null, never a perfect-looking 0.
    for key, value in s.items():
        if "tail" in key and key != "tail_window_s" and value is not None:
            problems.append(f"summary.json {key} = {value} after an interrupted run (must be null)")
    return problems


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("enclose")
    ap.add_argument("source")
    ap.add_argument("--kind", action="append", help="only these input kinds")
    ap.add_argument("--name", help="only cases whose name contains this")
    ap.add_argument("--list", action="store_true")
    ap.add_argument("--report", help="write every case's outcome as JSON here")
    a = ap.parse_args()
    global ENCLOSE
    ENCLOSE = os.path.abspath(a.enclose)
    all_cases = [c for c in cases(os.path.abspath(a.source)) if (not a.kind or c.kind in a.kind)
                 and (not a.name or a.name in c.name)]
    if a.list:
        for c in all_cases:
            print(c.kind, c.name, " ".join(c.args))
        return 0
    base_work = tempfile.mkdtemp(prefix="enclose-faults-")
    by_kind, failures, report = {}, [], []
    for c in all_cases:
        problems, rc, line = run_case(os.path.abspath(a.enclose), os.path.abspath(a.source), c, base_work)
        k = by_kind.setdefault(c.kind, [0, 0])
        k[0] += 1
        k[1] += not problems
        report.append({"kind": c.kind, "name": c.name, "exit": rc, "message": line, "problems": problems})
        if problems:
            failures.append(c)
            print(f"FAIL {c.kind}/{c.name}: exit {rc}: " + "; ".join(problems), flush=True)
    print("\ninput kind        cases  clean")
    for kind, (n, ok) in by_kind.items():
        print(f"{kind:16} {n:6} {ok:6}")
    total = sum(n for n, _ in by_kind.values())
    print(f"{'all':16} {total:6} {total - len(failures):6}")
    if a.report:
        with open(a.report, "w") as f:
            json.dump(report, f, indent=1)
    shutil.rmtree(base_work, ignore_errors=True)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
