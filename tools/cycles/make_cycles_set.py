#!/usr/bin/python3
"""Path-traced image sets in the project's format (datasets/README.md), drawn by Blender's
Cycles from a spec file:

    /usr/bin/python3 tools/cycles/make_cycles_set.py SPEC.yaml --out DIR [--enclose build/enclose]
                     [--blender blender] [--work DIR] [--seed-offset N] [--only N]

1. The spec's geometry (an image-set spec's groups: distance, image offset, height, tilt,
   occluders, robots, clutter, the lighting presets' sun directions and shadow posts) goes
   to `enclose dataset make --scenes-only`, which writes the truth (labels.jsonl, the
   project's exact silhouette geometry) and every image's scene (scenes.jsonl).
2. Each image's looks are drawn, seeded, from the group's lists: the target's and the
   robots' principled materials, the ground, the sky, a photograph on a wall behind the
   target, the sensor, JPEG quality.
3. Blender (tools/cycles/render_views.py) renders each scene's linear radiance. Cycles
   adds only the light.
4. Here the camera is applied to that radiance: exposure, defocus (a pillbox PSF), shot
   and read noise, the transfer curve (linear or sRGB), 8-bit quantisation, PNG or JPEG.

Needs Debian's blender (3.4), python3-numpy, python3-yaml and python3-pil; libapriltag
for the tag patterns. Not part of CI: the shipped set's images are what the tests read.
"""

import argparse
import ctypes
import ctypes.util
import hashlib
import json
import math
import os
import random
import shutil
import subprocess
import sys

import numpy as np
import yaml
from PIL import Image

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))

# The looks a spec names (linear reflectances; Blender's principled BSDF parameters).
MATERIALS = {
    "grey_matte": {"color": [0.45, 0.45, 0.45], "roughness": 0.9, "specular": 0.5},
    "grey_satin": {"color": [0.55, 0.55, 0.55], "roughness": 0.45, "specular": 0.5},
    "orange_matte": {"color": [0.80, 0.38, 0.12], "roughness": 0.85, "specular": 0.5},
    "orange_gloss": {"color": [0.80, 0.38, 0.12], "roughness": 0.2, "specular": 0.6},
    "blue_coat": {"color": [0.10, 0.22, 0.55], "roughness": 0.5, "specular": 0.5, "clearcoat": 1.0,
                  "clearcoat_roughness": 0.03},
    "red_coat": {"color": [0.60, 0.06, 0.05], "roughness": 0.6, "specular": 0.5, "clearcoat": 1.0,
                 "clearcoat_roughness": 0.08},
    "white_plastic": {"color": [0.78, 0.78, 0.75], "roughness": 0.3, "specular": 0.5},
    "dark_rubber": {"color": [0.06, 0.06, 0.06], "roughness": 0.7, "specular": 0.4},
    "green_satin": {"color": [0.12, 0.40, 0.15], "roughness": 0.4, "specular": 0.5},
}
GROUNDS = {
    "plain_grey": {"kind": "plain", "color": [0.30, 0.30, 0.29], "roughness": 0.9},
    "sand": {"kind": "plain", "color": [0.45, 0.36, 0.24], "roughness": 0.95},
    "grass": {"kind": "noise", "color": [0.05, 0.14, 0.03], "color_b": [0.12, 0.22, 0.05], "roughness": 0.9,
              "scale": 25.0},
    "asphalt": {"kind": "noise", "color": [0.06, 0.06, 0.06], "color_b": [0.20, 0.20, 0.19], "roughness": 0.8,
                "scale": 40.0},
    "checker": {"kind": "checker", "color": [0.42, 0.42, 0.40], "color_b": [0.30, 0.31, 0.30], "roughness": 0.8,
                "tile_size": 0.5},
    "blue_floor": {"kind": "plain", "color": [0.10, 0.15, 0.30], "roughness": 0.6},
}
SKIES = {
    "sun_and_sky": {"sky": "nishita", "sun_strength": 4.0, "sky_strength": 0.25},
    "hazy_sun": {"sky": "nishita", "sun_strength": 2.5, "sky_strength": 0.35, "air": 2.0, "dust": 6.0},
    "overcast": {"sky": "overcast", "sky_color": [0.80, 0.82, 0.85]},
}
# The camera: full well and read noise [electrons] (shot noise is Poisson in the electrons).
SENSORS = {
    "ideal": None,
    "daylight": {"full_well": 6000.0, "read": 4.0},
    "low_light": {"full_well": 900.0, "read": 6.0},
}
BACKDROPS_DIR = "/usr/share/doc/opencv-doc/examples/data"


def fail(msg):
    sys.exit(f"make_cycles_set.py: {msg}")


def tag_bits(ids):
    """tag36h11 patterns (10 x 10 cells with the white border, 1: white) from libapriltag."""
    name = ctypes.util.find_library("apriltag") or "libapriltag.so.3"
    lib = ctypes.CDLL(name)

    class ImageU8(ctypes.Structure):
        _fields_ = [("width", ctypes.c_int32), ("height", ctypes.c_int32), ("stride", ctypes.c_int32),
                    ("buf", ctypes.POINTER(ctypes.c_uint8))]

    lib.tag36h11_create.restype = ctypes.c_void_p
    lib.apriltag_to_image.restype = ctypes.POINTER(ImageU8)
    lib.apriltag_to_image.argtypes = [ctypes.c_void_p, ctypes.c_uint32]
    libc = ctypes.CDLL(None)  # image_u8_destroy is not exported: free its buffer and itself
    libc.free.argtypes = [ctypes.c_void_p]
    lib.tag36h11_destroy.argtypes = [ctypes.c_void_p]
    family = lib.tag36h11_create()
    out = {}
    for tag_id in sorted(ids):
        ptr = lib.apriltag_to_image(family, tag_id)
        img = ptr.contents
        out[str(tag_id)] = [1 if img.buf[y * img.stride + x] > 127 else 0 for y in range(img.height)
                            for x in range(img.width)]
        libc.free(ctypes.cast(img.buf, ctypes.c_void_p))
        libc.free(ctypes.cast(ptr, ctypes.c_void_p))
    lib.tag36h11_destroy(family)
    return out


def read_jsonl(path):
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


def geometry_spec(spec):
    """The spec's geometry as an image-set spec for `enclose dataset make`."""
    geo = dict(spec.get("geometry", {}))
    geo["name"] = spec["name"]
    geo["seed"] = spec.get("seed", 1)
    geo["color"] = True
    geo["groups"] = [dict(g.get("geometry", {}), name=g["name"], count=g.get("count", 1)) for g in spec["groups"]]
    return geo


def choose(rng, group, key, table, default):
    names = group.get(key, [default])
    if not isinstance(names, list) or not names:
        fail(f"groups[{group['name']}].{key}: must be a non-empty list")
    name = names[rng.randrange(len(names))]
    if table is not None and name not in table:
        fail(f"groups[{group['name']}].{key}: '{name}' is not one of {', '.join(sorted(table))}")
    return name


def backdrop_for(scene, label, photo, rng):
    """A wall 3-7 m behind the target, facing the camera, with the photograph on it."""
    target = next(o for o in label["objects"] if o["object_id"] == -1)
    cam = np.array(scene["camera"]["T_WC"])[:3, 3]
    c = np.array(target["center_W"])
    away = c - cam[:2]
    away /= np.linalg.norm(away)
    centre = c + away * (target["radius"] + 3.0 + 4.0 * rng.random())
    return {"image": os.path.join(BACKDROPS_DIR, photo), "width": 9.0 + 4.0 * rng.random(),
            "center_W": centre.tolist(), "yaw": math.atan2(-away[1], -away[0]), "bottom": 0.0}


def pillbox(radius):
    r = int(math.ceil(radius))
    y, x = np.mgrid[-r - 1:r + 2, -r - 1:r + 2]
    # Area of the disc in each pixel, by 8 x 8 supersampling.
    s = (np.arange(8) + 0.5) / 8 - 0.5
    k = np.zeros(x.shape)
    for dy in s:
        for dx in s:
            k += ((x + dx) ** 2 + (y + dy) ** 2 <= radius * radius)
    return k / k.sum()


def convolve(img, kernel):
    """Same-size convolution, edges replicated (FFT)."""
    kh, kw = kernel.shape
    ph, pw = kh // 2, kw // 2
    padded = np.pad(img, ((ph, ph), (pw, pw), (0, 0)), mode="edge")
    H, W = padded.shape[:2]
    kf = np.fft.rfft2(kernel, s=(H, W))
    out = np.empty_like(img)
    for ch in range(img.shape[2]):
        full = np.fft.irfft2(np.fft.rfft2(padded[:, :, ch]) * kf, s=(H, W))
        out[:, :, ch] = full[2 * ph:2 * ph + img.shape[0], 2 * pw:2 * pw + img.shape[1]]
    return out


def srgb_encode(x):
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(np.maximum(x, 0.0031308), 1 / 2.4) - 0.055)


def develop(radiance, look, seed):
    """The camera on the linear radiance: exposure, defocus, noise, transfer, 8 bits."""
    lum = radiance @ np.array([0.2126, 0.7152, 0.0722])
    if not look["color"]:
        radiance = lum[:, :, None]  # a monochrome sensor: luminance (Rec. 709 weights)
    exposure = look["exposure_white"] / max(np.percentile(lum, 99.0), 1e-6)
    x = radiance * exposure
    if look["defocus_px"] > 0:
        x = convolve(x, pillbox(look["defocus_px"]))
    sensor = SENSORS[look["sensor"]]
    rng = np.random.default_rng(seed)
    x = np.clip(x, 0.0, 1.0)
    if sensor:
        electrons = rng.poisson(x * sensor["full_well"]).astype(np.float64)
        electrons += rng.normal(0.0, sensor["read"], x.shape)
        x = np.clip(electrons / sensor["full_well"], 0.0, 1.0)
    if look["encoding"] == "srgb":
        x = srgb_encode(x)
    return np.clip(np.round(x * 255.0), 0, 255).astype(np.uint8), exposure


def edge_strips(label, half_width):
    """The rectangles [x0, y0, x1, y1) (pixels, rows top first) around each visible
    silhouette line of the target, from the label's truth: `half_width` px either side of
    the line over the rows between its ends, 6 rows past each. Rendered again with many
    samples, they take the path tracer's sampling noise out of the edges' positions."""
    cam, truth = label["camera"], label["truth"]
    w, h = cam["width"], cam["height"]
    T = np.array(cam["T_WC"], dtype=np.float64)
    R, t = T[:3, :3], T[:3, 3]
    strips = []
    for side in ("left", "right"):
        edge = truth.get(side)
        if not truth.get("target_present") or not edge or edge.get("visible_fraction", 0) <= 0:
            continue
        rows = []
        for end in ("top_W", "bottom_W"):
            p = R.T @ (np.array(edge[end], dtype=np.float64) - t)
            rows.append(cam["fy"] * p[1] / p[2] + cam["cy"] if p[2] > 0.05 else (0.0 if end == "top_W" else h))
        y0, y1 = max(0, int(math.floor(min(rows))) - 6), min(h, int(math.ceil(max(rows))) + 7)
        a, b, c = edge["line_px"]
        if y1 <= y0 or abs(a) < 1e-9:
            continue
        us = [-(b * y + c) / a for y in (y0, y1)]
        x0, x1 = max(0, int(math.floor(min(us))) - half_width), min(w, int(math.ceil(max(us))) + half_width + 1)
        if x1 > x0:
            strips.append([x0, y0, x1, y1])
    return strips


def with_strips(radiance, strips):
    """The whole render with each strip's pixels from its own render (one pixel in from the
    rectangle's sides: a border render's own edge pixels are not relied on)."""
    out = radiance.copy()
    for s in strips:
        x0, y0, x1, y1 = s["rect"]
        strip = np.load(s["out"]).astype(np.float64)
        out[y0 + 1:y1 - 1, x0 + 1:x1 - 1] = strip[y0 + 1:y1 - 1, x0 + 1:x1 - 1]
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("spec")
    ap.add_argument("--out", required=True)
    ap.add_argument("--enclose", default=os.path.join(ROOT, "build", "enclose"))
    ap.add_argument("--blender", default="blender")
    ap.add_argument("--work", help="folder for the radiance renders (default: OUT.work); kept, so a rerun resumes "
                                   "(a render is named by the hash of its view and sampling)")
    ap.add_argument("--seed-offset", type=int, default=0,
                    help="added to every Cycles seed: the same views with other sampling noise (seed repeats)")
    ap.add_argument("--only", type=int, default=0, help="render only the first N views")
    args = ap.parse_args()
    with open(args.spec) as f:
        spec = yaml.safe_load(f)
    for key in ("name", "groups"):
        if key not in spec:
            fail(f"{args.spec}: {key}: missing")
    out = os.path.abspath(args.out)
    work = os.path.abspath(args.work or out + ".work")
    os.makedirs(work, exist_ok=True)
    geo_path = os.path.join(work, "geometry.yaml")
    with open(geo_path, "w") as f:
        yaml.safe_dump(geometry_spec(spec), f, sort_keys=False)
    geo_dir = os.path.join(work, "geometry")
    subprocess.run([args.enclose, "dataset", "make", geo_path, "--out", geo_dir, "--scenes-only"], check=True)
    labels = read_jsonl(os.path.join(geo_dir, "labels.jsonl"))
    scenes = read_jsonl(os.path.join(geo_dir, "scenes.jsonl"))
    labels, scenes = labels[1:], scenes[1:]  # past their header lines
    if args.only:
        labels, scenes = labels[:args.only], scenes[:args.only]
    groups = {g["name"]: g for g in spec["groups"]}
    render = spec.get("render", {})
    sampling = {"samples": render.get("samples", 256), "adaptive_threshold": render.get("adaptive_threshold", 0.002),
                "filter_width_px": render.get("filter_width_px", 1.5)}
    edge_samples = int(render.get("edge_samples", 0))
    strip_half_width = int(render.get("edge_strip_half_width_px", 16))
    views, looks = [], []
    for i, (label, scene) in enumerate(zip(labels, scenes)):
        g = groups[label["group"]]
        rng = random.Random(f"{spec.get('seed', 1)}/{i}")
        look = {
            "target_material": choose(rng, g, "material", MATERIALS, "grey_matte"),
            "robot_material": choose(rng, g, "robot_material", MATERIALS, "white_plastic"),
            "ground": choose(rng, g, "ground", GROUNDS, "plain_grey"),
            "sky": choose(rng, g, "sky", SKIES, "sun_and_sky"),
            "sensor": choose(rng, g, "sensor", SENSORS, "ideal"),
            "defocus_px": float(choose(rng, g, "defocus_px", None, 0.0)),
            "jpeg_quality": int(choose(rng, g, "jpeg_quality", None, 0)),
            "encoding": choose(rng, g, "encoding", None, "linear"),
            "color": bool(g.get("color", True)),
            "exposure_white": float(choose(rng, g, "exposure_white", None, 0.9)),
            "backdrop": choose(rng, g, "backdrop", None, "none"),
        }
        if label["params"].get("lighting") == "flat_sky":
            look["sky"] = "overcast"
        view = {"scene": scene, "seed": int(hashlib.sha1(f"{i}".encode()).hexdigest()[:6], 16) + args.seed_offset,
                "light": SKIES[look["sky"]], "ground": GROUNDS[look["ground"]],
                "target_look": MATERIALS[look["target_material"]], "other_look": MATERIALS[look["robot_material"]]}
        if look["backdrop"] != "none":
            view["backdrop"] = backdrop_for(scene, label, look["backdrop"], rng)
        # A render is reused only for the same view and sampling: its name holds their hash.
        key = hashlib.sha1(json.dumps([view, sampling], sort_keys=True).encode()).hexdigest()[:16]
        view["out"] = os.path.join(work, f"radiance_{i:06d}_{key}.npy")
        if edge_samples > 0:
            view["strips"] = []
            for rect in edge_strips(label, strip_half_width):
                strip_key = hashlib.sha1(json.dumps([key, rect, edge_samples]).encode()).hexdigest()[:16]
                view["strips"].append({"rect": rect, "samples": edge_samples,
                                       "out": os.path.join(work, f"strip_{i:06d}_{strip_key}.npy")})
        views.append(view)
        looks.append(look)
    ids = {t for s in scenes for c in s["cylinders"] for t in c["tags"]["ids"]}
    job = dict(sampling, tag_bits=tag_bits(ids), views=views)
    job_path = os.path.join(work, f"job_s{args.seed_offset}.json")
    with open(job_path, "w") as f:
        json.dump(job, f)
    subprocess.run([args.blender, "-b", "--python-exit-code", "1", "-P", os.path.join(HERE, "render_views.py"), "--",
                    job_path], check=True, stdout=subprocess.DEVNULL)
    version = subprocess.run([args.blender, "-b", "--version"], capture_output=True, text=True).stdout.split("\n")[0]
    if os.path.isdir(os.path.join(out, "images")):
        shutil.rmtree(os.path.join(out, "images"))
    os.makedirs(os.path.join(out, "images"), exist_ok=True)
    shutil.copyfile(args.spec, os.path.join(out, "spec.yaml"))
    head = {"format": "enclose-image-set", "version": 1, "name": spec["name"], "spec": "spec.yaml",
            "renderer": f"{version.strip()} Cycles, path traced, {job['samples']} samples (adaptive "
                        f"{job['adaptive_threshold']})"
                        + (f", {edge_samples} within {strip_half_width} px of each silhouette line" if edge_samples else "")
                        + f", Blackman-Harris {job['filter_width_px']} px; geometry and truth by enclose dataset make "
                        f"--scenes-only",
            "antialiasing": "path traced", "images": len(views)}
    tmp = os.path.join(out, "labels.jsonl.tmp")
    with open(tmp, "w") as f:
        f.write(json.dumps(head) + "\n")
        for i, (label, view, look) in enumerate(zip(labels, views, looks)):
            radiance = with_strips(np.load(view["out"]).astype(np.float64), view.get("strips", []))
            image, exposure = develop(radiance, look, seed=1000 + i)
            name = f"images/{i:06d}." + ("jpg" if look["jpeg_quality"] else "png")
            pil = Image.fromarray(image[:, :, 0], "L") if image.shape[2] == 1 else Image.fromarray(image, "RGB")
            if look["jpeg_quality"]:
                pil.save(os.path.join(out, name), quality=look["jpeg_quality"], subsampling=2)
            else:
                pil.save(os.path.join(out, name), optimize=True)
            label["file"] = name
            # The looks as flat params: the edge benchmark breaks its figures down by them.
            label["params"].update({"material": look["target_material"], "robot_material": look["robot_material"],
                                    "ground": look["ground"], "sky": look["sky"], "sensor": look["sensor"],
                                    "defocus_px": look["defocus_px"], "jpeg_quality": look["jpeg_quality"],
                                    "backdrop": look["backdrop"], "encoding": look["encoding"],
                                    "color": look["color"], "exposure": exposure, "renderer": "cycles",
                                    # The project's own names: `blur` the defocus radius [px], `noise` its
                                    # Gaussian sigma (none here: the sensor's shot and read noise instead).
                                    "blur": look["defocus_px"], "noise": 0.0})
            # Neither renderer's glossy-rim model is claimed: perception is told nothing of the finish.
            for o in label["objects"]:
                o.pop("rim_reflectance", None)
            if look["encoding"] == "srgb":
                label["camera"]["transfer"] = "srgb"
            else:
                label["camera"].pop("transfer", None)
            f.write(json.dumps(label) + "\n")
    os.replace(tmp, os.path.join(out, "labels.jsonl"))
    print(f"make_cycles_set.py: {len(views)} images in {out}")


if __name__ == "__main__":
    main()
