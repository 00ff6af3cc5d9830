"""The score stage of ``studio process`` (docs/design.md, Metrics), in memory.

Every method's shadows are compared on the method's own canonical plane (its g and h): the
reference meshes (the hull, and the true mesh when the sequence has one) are rasterised on
that plane once per frame, plane and light (:class:`References`), and those same rasters
give the IoUs, the flicker and the temporal error. Keys of a frame's row, per light ``L``
and method ``M`` (``cnn``, ``baseline_a``, ``baseline_b``, ``cnn_<temporal>``):

- ``L/M_vs_hull_iou``, ``L/M_vs_hull_dice`` (and ``_vs_truth_`` with a truth), ``L/hull_vs_truth_iou``;
- ``L/M_flicker``: 1 - IoU of the method's shadow and its previous frame's, the previous one
  warped onto this frame's plane (so the plane's own motion does not count); ``L/hull_flicker``
  likewise for the hull, rasterised on the CNN's plane of this frame;
- ``L/M_temporal_err``: |(P_t xor P_t-1) xor (R_t xor R_t-1)| / |P_t or R_t|, R the hull: the part
  of the method's change that the hull's change does not explain;
- ``hull_g_err_cm``, ``hull_h_err_pct``, ``cnn_g_err_cm``, ... (truth only); ``M_ms``, ``hull_ms``.

An IoU over two empty masks is undefined: it is written as null and left out of the means.
"""

from __future__ import annotations

import csv
import io

import numpy as np

from calib.virtual import CanonicalFrame
from recon.shadow import canonical_shadow
from reports.metrics import defined_mean, dice, iou, root_errors
from studio.pipeline.cnn_stage import Prediction
from studio.pipeline.hull_stage import HullFrame, hull_mesh, skipped_frames
from studio.pipeline.scene import Scene
from temporal.flicker import temporal_error
from temporal.textures import warp_to


class References:
    """Reference meshes' canonical shadows on any plane, rasterised once per (plane, mesh)."""

    def __init__(self, scene: Scene, hulls: dict[int, HullFrame]):
        self.scene, self.hulls, self.truth = scene, hulls, scene.seq.truth
        self._cache: dict[tuple, np.ndarray] = {}
        self._truth_meshes: dict[int, tuple] = {}
        self._hull_meshes: dict[int, tuple] = {}

    def mesh(self, ref: str, f: int):
        """((V, 3), (F, 3)) of reference ``ref`` ("hull" or "truth") at frame ``f``, or None."""
        if ref == "hull":
            h = self.hulls.get(f)
            if h is None:
                return None
            if f not in self._hull_meshes:
                m = hull_mesh(self.scene, h)
                self._hull_meshes = {f: (m.vertices, m.faces)}  # keep one frame: they are big
            return self._hull_meshes[f]
        if self.truth is None:
            return None
        if f not in self._truth_meshes:
            self._truth_meshes = {f: self.truth.mesh(f)}  # keep one frame: they are big
        return self._truth_meshes[f]

    def on(self, ref: str, f: int, frame: CanonicalFrame) -> np.ndarray | None:
        """(K, N, N) bool: reference ``ref`` of frame ``f`` on ``frame``'s planes, or None without it."""
        key = (ref, f, id(frame))
        if key not in self._cache:
            m = self.mesh(ref, f)
            if m is None:
                return None
            n = frame.n
            self._cache[key] = np.array([canonical_shadow(m[0], m[1], frame, L) for L in self.scene.light_positions],
                                        bool).reshape(-1, n, n)
        return self._cache[key]

    def drop_before(self, f: int) -> None:
        self._cache = {k: v for k, v in self._cache.items() if k[1] >= f - 1}


def score_frame(scene: Scene, preds: dict[str, Prediction], refs: References, f: int) -> dict:
    """One frame's canonical IoU and Dice per light and method against each reference."""
    row: dict = {}
    if not preds:
        return row
    plane = preds["cnn"].canonical if "cnn" in preds else next(iter(preds.values())).canonical
    for k, name in enumerate(scene.light_names):
        for method, p in preds.items():
            for ref in ("hull", "truth"):
                r = refs.on(ref, f, p.canonical)
                if r is not None:
                    row[f"{name}/{method}_vs_{ref}_iou"] = float(iou(p.shadows[k], r[k]))
                    row[f"{name}/{method}_vs_{ref}_dice"] = float(dice(p.shadows[k], r[k]))
        hull, truth = refs.on("hull", f, plane), refs.on("truth", f, plane)
        if hull is not None and truth is not None:
            row[f"{name}/hull_vs_truth_iou"] = float(iou(hull[k], truth[k]))
    return row


def temporal_row(scene: Scene, prev: dict[str, Prediction], cur: dict[str, Prediction], refs: References,
                 f0: int, f1: int) -> dict:
    """Flicker and temporal error of frame ``f1`` against ``f0``, on ``f1``'s planes (module docstring)."""
    row: dict = {}
    for k, (name, L) in enumerate(zip(scene.light_names, scene.light_positions)):
        for method, p in cur.items():
            if method not in prev:
                continue
            before = warp_to(prev[method].shadows[k], prev[method].canonical, p.canonical, L) >= 0.5
            now = p.shadows[k] >= 0.5
            row[f"{name}/{method}_flicker"] = 1.0 - float(iou(now, before))
            r1, r0 = refs.on("hull", f1, p.canonical), refs.on("hull", f0, p.canonical)
            if r1 is not None and r0 is not None:
                row[f"{name}/{method}_temporal_err"] = float(temporal_error(np.stack([before, now]),
                                                                             np.stack([r0[k], r1[k]]))[0])
                if method == "cnn":
                    row[f"{name}/hull_flicker"] = 1.0 - float(iou(r1[k], r0[k]))
    return row


def reference_name(summary: dict) -> str:
    """``truth`` where the sequence has one, else ``hull``: what the methods are scored against."""
    return "truth" if any(k.endswith("_vs_truth_iou") for k in summary["means"]) else "hull"


def light_mean(summary: dict, method: str, key: str) -> float:
    """The mean over the lights of ``summary["means"]["<light>/<method>_<key>"]`` (NaN where undefined)."""
    means = summary["means"]
    return defined_mean([means.get(f"{l}/{method}_{key}", np.nan) for l in summary["light_names"]])


def prefixed_root_errors(g, h, truth_g, truth_h, prefix: str) -> dict:
    """``{prefix}_g_err_cm`` (in the floor plane) and ``{prefix}_h_err_pct`` (reports.metrics.root_errors)."""
    errs = root_errors(g, h, truth_g, truth_h, Scene.up)
    return {f"{prefix}_{k}": float(v) for k, v in errs.items()}


def _root_row(scene: Scene, hull: HullFrame | None, preds: dict[str, Prediction], f: int) -> dict:
    truth, row = scene.seq.truth, {}
    if truth is None:
        return row
    tg, th = truth.g(f), truth.h(f)
    if hull is not None:
        row.update(prefixed_root_errors(hull.g, hull.h, tg, th, "hull"))
    for method, p in preds.items():
        if not method.startswith("baseline"):  # the baselines share the CNN's frame
            row.update(prefixed_root_errors(p.canonical.g, p.canonical.h, tg, th, method))
    return row


def score_sequence(scene: Scene, hulls: dict[int, HullFrame], preds: dict[int, dict[str, Prediction]]) -> dict:
    """The summary of ``scores.json``: per-frame rows (module docstring), flicker summaries, means, and
    ``skipped``: the frames left out before the stages (an empty monocular mask) or without a hull."""
    refs = References(scene, hulls)
    rows, prev_f = [], None
    for f in scene.frames:
        cur = preds.get(f, {})
        hull = hulls.get(f)
        row = {"frame": f, "hull_ok": hull is not None, **score_frame(scene, cur, refs, f)}
        if prev_f is not None:
            row.update(temporal_row(scene, preds.get(prev_f, {}), cur, refs, prev_f, f))
        row.update(_root_row(scene, hull, cur, f))
        row.update({f"{m}_ms": round(p.ms, 2) for m, p in cur.items()})
        if hull is not None:
            row["hull_ms"] = hull.record["ms"]["total"]
        rows.append(row)
        prev_f = f
        refs.drop_before(f)
    methods = list(dict.fromkeys(m for p in preds.values() for m in p))
    no_hull = [{"frame": f, "why": "no visual hull (recon/subject.json says why)"} for f in scene.frames if f not in hulls]
    return {"sequence": str(scene.seq.root), "camera": scene.mono, "hull_cameras": scene.hull_cameras,
            "lights": [list(s.position) for s in scene.lights], "light_names": scene.light_names,
            "methods": methods, "frames": rows, "skipped": skipped_frames(scene, no_hull),
            "flicker": flicker_summary(scene, rows, methods), "means": means(rows)}


def flicker_summary(scene: Scene, rows, methods) -> dict:
    """light -> {"hull": mean flicker, method: {"flicker", "excess", "temporal_err"}} (means over frames)."""
    out = {}
    for name in scene.light_names:
        hull = np.array([r.get(f"{name}/hull_flicker", np.nan) for r in rows], float)
        entry = {"hull": defined_mean(hull)}
        for m in methods:
            fl = np.array([r.get(f"{name}/{m}_flicker", np.nan) for r in rows], float)
            te = np.array([r.get(f"{name}/{m}_temporal_err", np.nan) for r in rows], float)
            entry[m] = {"flicker": defined_mean(fl), "excess": defined_mean(np.abs(fl - hull)), "temporal_err": defined_mean(te)}
        out[name] = entry
    return out


def means(rows) -> dict:
    """key -> mean over the rows that have a defined (non-NaN) float value for it."""
    keys = sorted({k for r in rows for k, v in r.items() if isinstance(v, float)})
    return {k: defined_mean([r[k] for r in rows if k in r]) for k in keys}


def scores_csv(rows) -> str:
    """The rows as CSV (undefined values are empty cells)."""
    keys = list(dict.fromkeys(k for r in rows for k in r))
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=keys)
    w.writeheader()
    w.writerows([{k: ("" if isinstance(v, float) and v != v else v) for k, v in r.items()} for r in rows])
    return buf.getvalue()
