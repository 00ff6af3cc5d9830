"""Geometric rules for one view's floor contact point g, against the truth (docs/cnn/README.md,
"A better root from one camera"). An experiment: none of these rules is used by studio.

    .venv/bin/python scripts/root_heuristics.py TEST_DATASET [SEQ_DIR ...] [--limit 400]

TEST_DATASET is a ``studio synth dataset`` folder (its test split's image masks, cameras and true g);
each SEQ_DIR a synthetic sequence with truth/. Prints the mean g error of each rule.
"""

from __future__ import annotations

import argparse

import cv2
import numpy as np

from calib.plane import Plane
from studio.canonical.canonicalize import estimate_subject, image_up
from studio.canonical.data import entry_camera, load_split, unpack_masks
from studio.sequence.loader import open_sequence

FLOOR, UP = Plane.floor(), np.array([0.0, 0.0, 1.0])


def bottom_parts(mask, cam, band: float):
    """Connected parts of the mask's lowest ``band`` (along image up): [(pixels (K, 2), heights (K,))], extent."""
    ys, xs = np.nonzero(mask)
    px = np.stack([xs, ys], 1).astype(float)
    d = image_up(cam, px.mean(0), UP)
    s = px @ d
    lo, hi = s.min(), s.max()
    keep = s <= lo + band * (hi - lo)
    sub = np.zeros(mask.shape, np.uint8)
    sub[ys[keep], xs[keep]] = 1
    n, lab = cv2.connectedComponents(sub)
    parts = []
    for k in range(1, n):
        yy, xx = np.nonzero(lab == k)
        p = np.stack([xx, yy], 1).astype(float)
        parts.append((p, p @ d))
    return parts, d, hi - lo


def floor_mean(cam, px) -> np.ndarray:
    hits = cam.intersect_plane(px, FLOOR)
    return hits[np.all(np.isfinite(hits), 1)].mean(0)


def feet(mask, cam, band=0.12, foot=0.02):
    """(per sizable bottom part: (its lowest ``foot`` pixels, their lowest height)), extent."""
    parts, d, ext = bottom_parts(mask, cam, band)
    big = max(len(p) for p, _ in parts)
    return [(p[s <= s.min() + foot * ext], s.min()) for p, s in parts if len(p) >= 0.15 * big], d, ext


def two_feet(mask, cam):
    return np.mean([floor_mean(cam, low) for low, _ in feet(mask, cam)[0]], 0)


def farther_foot(mask, cam):
    return floor_mean(cam, max(feet(mask, cam)[0], key=lambda f: f[1])[0])


def column_bottoms(mask, cam, band=0.04):
    parts, d, ext = bottom_parts(mask, cam, 1.0)
    px, s = parts[0] if len(parts) == 1 else (np.concatenate([p for p, _ in parts]), np.concatenate([s for _, s in parts]))
    col = np.round(px @ np.array([-d[1], d[0]])).astype(int)
    order = np.lexsort((s, col))
    _, first = np.unique(col[order], return_index=True)
    low, ls = px[order][first], s[order][first]
    return floor_mean(cam, low[ls <= s.min() + band * ext])


def legs_only(mask, cam, region=0.3, ratio=1.4, spread=0.12):
    """Bottom parts whose geodesic path from the hip is at most ``ratio`` times the straight line."""
    from skimage.graph import MCP_Geometric

    m = mask.astype(np.uint8)
    parts, d, ext = bottom_parts(mask, cam, region)
    dt = cv2.distanceTransform(m, cv2.DIST_L2, 5)
    ys, xs = np.nonzero(m)
    px = np.stack([xs, ys], 1).astype(float)
    s = px @ d
    core = px[dt[ys, xs] >= 0.6 * dt.max()].mean(0)
    hip = px[np.argmin(np.sum((px - (core + (s.min() + 0.5 * ext - core @ d) * d)) ** 2, 1))]
    dist, _ = MCP_Geometric(np.where(m > 0, 1.0, np.inf)).find_costs([(int(hip[1]), int(hip[0]))])
    cands = []
    for p, ps in parts:
        if len(p) < 0.02 * m.sum() * region:
            continue
        low = p[ps <= ps.min() + 0.02 * ext]
        geo = dist[low[:, 1].astype(int), low[:, 0].astype(int)].min()
        cands.append((geo / max(np.linalg.norm(low - hip, axis=1).min(), 1.0), low, ps.min()))
    legs = [c for c in cands if c[0] <= ratio] or cands
    lowest = min(c[2] for c in legs)
    return np.mean([floor_mean(cam, low) for _, low, h in legs if h <= lowest + spread * ext], 0)


RULES = {"lowest 2% (shipped)": lambda m, c: estimate_subject(m, c).g, "two feet": two_feet,
         "farther foot": farther_foot, "column bottoms 4%": column_bottoms, "legs only": legs_only}


def views(path, limit):
    if (path / "dataset.json").exists():
        s = load_split(path, "test")
        w = int(s.arrays["image_width"])
        for i in np.linspace(0, len(s) - 1, min(limit, len(s))).astype(int):
            yield unpack_masks(s.arrays["image"][i], w), entry_camera(s, i), s.arrays["g_true"][i]
        return
    seq = open_sequence(path)
    for f in seq.frames:
        for name in seq.names:
            m = seq.mask(name, f)
            if m.any():
                yield m, seq.camera(name), np.asarray(seq.truth.g(f))


def main():
    from pathlib import Path

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("data", nargs="+", type=Path)
    ap.add_argument("--limit", type=int, default=400)
    a = ap.parse_args()
    for path in a.data:
        errs = {k: [] for k in RULES}
        for m, cam, gt in views(path, a.limit):
            for k, rule in RULES.items():
                g = rule(m != 0, cam)
                errs[k].append(100 * np.hypot(*(g - gt)[:2]))
        n = len(next(iter(errs.values())))
        print(f"{path} ({n} views): " + "; ".join(f"{k} {np.mean(v):.1f} cm" for k, v in errs.items()))


if __name__ == "__main__":
    main()
