"""Where a path-traced set's edge errors come from: each clean view's silhouette rows fitted
against the truth with the image formation known, outside enclose's own code.

    /usr/bin/python3 tools/cycles/edge_residuals.py datasets/image_sets/cycles_physical [--psf-scan] [--only 000033]

Each row of each silhouette edge (16 rows over the middle 80% of the side) is fitted, in
linear light (the sRGB decode where the record says srgb; grey = the mean of R, G, B), by
least squares with the edge's position found on a 1/64 px ladder, under:
  - the pixel filter Cycles applies: Blackman-Harris over 2 x `filter_width_px` (Cycles
    doubles the width it is given for this filter; `--psf-scan` shows the residual is least
    there), with no pixel box beside it (the filter replaces the box);
  - `limb`: the background b0 + b1 x meeting the side's shading t0 + t1 cos(a) + t2 sin(a),
    a the normal's turn from the tangent point, from the truth's geometry (exact for a
    Lambertian side under any distant light that reaches the whole window, with no
    terminator inside it);
  - `sqrt`: the model method's terms instead (t1 sqrt(x) + t2 x, edge_model.hpp);
  - `limb+fresnel`: the same as `limb`, with a rim that mirrors the background by Fresnel's
    reflectance at the grazing angle (Schlick's form with F0 = 0.04, a dielectric of index
    1.5): T = F b0 + (1 - F)(t0 + t1 cos a + t2 sin a), no more free terms.
Printed: per edge the median of its rows' errors (px, + outward), then RMS and bias by group
and for near (<= 6.5 m) and far views. Needs numpy and PIL (Debian: python3-numpy,
python3-pil, both with python3-matplotlib).
"""

import argparse
import json
import math
import os
import sys

import numpy as np
from PIL import Image

STEP = 1.0 / 64.0  # the sub-pixel grid of the filter's samples and of the trial edges


def blackman_harris(width):
    t = np.arange(-width / 2 + STEP / 2, width / 2, STEP)
    z = 2 * np.pi * (t / width + 0.5)
    w = 0.35875 - 0.48829 * np.cos(z) + 0.14128 * np.cos(2 * z) - 0.01168 * np.cos(3 * z)
    return t, w / w.sum()


def srgb_decode(code):
    c = code / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def is_clean(p):
    return (p["target"] and p["noise"] == 0 and p.get("defocus_px", 0) == 0 and not p.get("jpeg_quality")
            and p["occluders"] == 0 and p["robots_in_view"] == 0 and p.get("sensor") == "ideal")


def linear_grey(folder, record):
    code = np.asarray(Image.open(os.path.join(folder, record["file"]))).astype(np.float64)
    lin = srgb_decode(code) if record["params"]["encoding"] == "srgb" else code / 255.0
    return lin[..., :3].mean(axis=2) if lin.ndim == 3 else lin


def project(record, p_w):
    cam = record["camera"]
    T = np.array(cam["T_WC"])
    p_c = T[:3, :3].T @ (np.asarray(p_w) - T[:3, 3])
    return cam["cx"] + cam["fx"] * p_c[0] / p_c[2], cam["cy"] + cam["fy"] * p_c[1] / p_c[2]


def limb_table(record, edge, height):
    """x (px inside the silhouette, along the row) against the normal's turn a from the
    tangent point and the cosine mu between normal and view, at `height` on the side."""
    cam_w = np.array(record["camera"]["position_W"])
    target = record["objects"][0]
    centre, r = np.array(target["center_W"] + [0.0]), target["radius"]
    radial = (np.array(edge["bottom_W"]) - centre)[:2] / r
    to_camera = (cam_w - centre)[:2]
    turn = 1 if radial[0] * to_camera[1] - radial[1] * to_camera[0] > 0 else -1  # towards the visible side
    a = np.linspace(0, 1.3, 2600)
    n = np.stack([np.cos(turn * a) * radial[0] - np.sin(turn * a) * radial[1],
                  np.sin(turn * a) * radial[0] + np.cos(turn * a) * radial[1], np.zeros_like(a)], 1)
    pts = centre + r * n
    pts[:, 2] = height
    u = np.array([project(record, p)[0] for p in pts])
    view = cam_w - pts
    mu = np.clip(np.sum(n * view, 1) / np.linalg.norm(view, axis=1), 0, 1)
    return np.abs(u - u[0]), a, mu


def design(d, model, limb, psf):
    """Each basis function's pixel responses, pixels centred d px from the edge (+ towards the target)."""
    t, w = psf
    x_tab, a_tab, mu_tab = limb
    s = d[:, None] + t[None, :]
    back, side = s < 0, s > 0
    x = np.maximum(s, 0)
    if model == "sqrt":  # the model method's own terms (edge_model.hpp): with t0, 1 - x spans x
        cos_a, sin_a = 1 - x, np.sqrt(x)
    else:
        cos_a, sin_a = np.interp(x, x_tab, np.cos(a_tab)), np.interp(x, x_tab, np.sin(a_tab))
    mirror = (1 - 0.04) * np.interp(x, x_tab, (1 - mu_tab) ** 5) if model == "limb+fresnel" else 0 * x
    cols = [back + side * mirror, back * np.minimum(s, 0), side * (1 - mirror), side * (1 - mirror) * cos_a,
            side * (1 - mirror) * sin_a]
    return np.stack([(c * w).sum(1) for c in cols], 1)


def fit_row(row, u_true, target_side, model, limb, psf, pixels=5):
    """The row's edge (column units) nearest the truth's within 1.5 px, and the fit's RMS."""
    reach = int(math.ceil(psf[0][-1]))
    centre = int(round(u_true))
    cols = np.arange(centre - target_side * (pixels + reach), centre + target_side * (pixels + reach + 1), target_side)
    if cols.min() < 0 or cols.max() >= row.size:
        return None
    y = row[cols]
    trials = np.arange(-1.5, 1.5 + 1e-9, STEP)
    rss = []
    for de in trials:
        a = design(target_side * (cols - (u_true + de)), model, limb, psf)
        coef = np.linalg.lstsq(a, y, rcond=None)[0]
        rss.append(float(((a @ coef - y) ** 2).sum()))
    rss = np.array(rss)
    k = int(np.argmin(rss))
    frac = 0.0
    if 0 < k < len(rss) - 1:
        curve = rss[k - 1] - 2 * rss[k] + rss[k + 1]
        if curve > 0:
            frac = float(np.clip(0.5 * (rss[k - 1] - rss[k + 1]) / curve, -0.5, 0.5))
    return u_true + trials[k] + frac * STEP, math.sqrt(rss[k] / len(y))


def edges_of(record):
    """(name, truth edge, rows, +1 where the target lies at higher columns)."""
    truth = record["truth"]
    for name, other in (("left", "right"), ("right", "left")):
        edge = truth.get(name)
        if not edge or edge["visible_fraction"] < 0.99 or not truth.get(other):
            continue
        v1, v2 = project(record, edge["bottom_W"])[1], project(record, edge["top_W"])[1]
        lo, hi = sorted((v1, v2))
        rows = np.unique(np.linspace(lo + 0.1 * (hi - lo), hi - 0.1 * (hi - lo), 16).astype(int))
        a, b, c = edge["line_px"]
        oa, ob, oc = truth[other]["line_px"]
        mid = 0.5 * (lo + hi)
        yield name, edge, rows, 1 if -(oc + ob * mid) / oa > -(c + b * mid) / a else -1


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("folder")
    ap.add_argument("--only", default="", help="a file name's part or a group: only those views")
    ap.add_argument("--psf-scan", action="store_true", help="median row residual against the filter's total width")
    ap.add_argument("--filter-width", type=float, default=1.5, help="the set's Cycles filter_width_px")
    ap.add_argument("--models", default="limb,limb+fresnel", help="comma-separated: sqrt, limb, limb+fresnel")
    args = ap.parse_args()
    lines = open(os.path.join(args.folder, "labels.jsonl")).read().splitlines()
    records = [json.loads(x) for x in lines[1:]]
    records = [r for r in records if is_clean(r["params"]) and (not args.only or args.only in r["file"]
                                                                  or args.only == r["group"])]
    widths = [1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0] if args.psf_scan else [2 * args.filter_width]
    models = ["limb"] if args.psf_scan else args.models.split(",")
    results = []
    for record in records:
        img = linear_grey(args.folder, record)
        for name, edge, rows, target_side in edges_of(record):
            a, b, c = edge["line_px"]
            height = 0.5 * (edge["bottom_W"][2] + edge["top_W"][2])
            limb = limb_table(record, edge, height)
            for width in widths:
                psf = blackman_harris(width)
                per_model = {}
                for model in models:
                    errors, rms = [], []
                    for v in rows:
                        u_true = -(c + b * v) / a
                        got = fit_row(img[v], u_true, target_side, model, limb, psf)
                        if got:
                            errors.append(target_side * (u_true - got[0]))
                            rms.append(got[1])
                    if errors:
                        per_model[model] = (float(np.median(errors)), float(np.median(rms)))
                if not per_model:
                    continue
                p = record["params"]
                results.append((record, name, width, per_model))
                print(f"{os.path.basename(record['file'])} {record['group']:16s} {p['distance']:5.1f} m {name:5s} "
                      f"{p['material']:13s} {p['lighting']:13s} {p['encoding']:6s} W {width:.1f} " +
                      " ".join(f"{m} {e:+.3f} (rms {r:.4f})" for m, (e, r) in per_model.items()), flush=True)
    if args.psf_scan:
        # Per edge, the width whose rows' median residual is least (an edge's misfit elsewhere
        # moves every width's residual alike, so the median over edges says less).
        best = {}
        for record, name, width, pm in results:
            key = (record["file"], name)
            if key not in best or pm["limb"][1] < best[key][1]:
                best[key] = (width, pm["limb"][1])
        for width in widths:
            rs = [pm["limb"][1] for _, _, w, pm in results if w == width]
            least = sum(1 for w, _ in best.values() if w == width)
            print(f"filter width {width:.1f} px: least residual on {least} of {len(best)} edges "
                  f"(median row residual {np.median(rs):.5f})")
        return
    def summary(label, chosen):
        for model in models:
            e = np.array([pm[model][0] for _, _, _, pm in chosen if model in pm])
            if len(e):
                print(f"{label:22s} {model:13s} edges {len(e):3d} RMS {math.sqrt(np.mean(e * e)):.3f} bias {e.mean():+.3f}")
    summary("all", results)
    summary("near (<= 6.5 m)", [x for x in results if x[0]["params"]["distance"] <= 6.5])
    summary("far (> 6.5 m)", [x for x in results if x[0]["params"]["distance"] > 6.5])
    for group in dict.fromkeys(x[0]["group"] for x in results):
        summary(group, [x for x in results if x[0]["group"] == group])


if __name__ == "__main__":
    sys.exit(main())
