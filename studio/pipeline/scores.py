"""The score stage of ``studio process`` (docs/design.md, Metrics), in memory.

Every shadow is compared on the CNN's own canonical plane (its g and h from one camera):
the reference meshes (the hull, and the true mesh when the sequence has one) are
rasterised on that plane once per frame and light (:func:`reference_shadows`), and
those same rasters give the IoUs and the flicker. An IoU over two empty masks is
undefined: it is written as null and left out of the means.
"""

from __future__ import annotations

import csv
import io

import numpy as np

from recon.shadow import canonical_shadow
from reports.metrics import dice, iou, root_errors
from studio.pipeline.cnn_stage import CnnFrame
from studio.pipeline.hull_stage import HullFrame
from studio.pipeline.scene import Scene
from temporal.flicker import excess_flicker, flicker


def reference_shadows(scene: Scene, cnn: CnnFrame, meshes: dict) -> dict[str, np.ndarray]:
    """name -> (K, N, N) bool: each reference mesh's canonical shadow on the CNN's planes.

    ``meshes`` maps a name ("hull", "truth") to ((V, 3) float, internal world; (F, 3) int).
    """
    n = cnn.canonical.n
    return {key: np.array([canonical_shadow(v, f, cnn.canonical, L) for L in scene.light_positions],
                          bool).reshape(-1, n, n) for key, (v, f) in meshes.items()}


def score_frame(scene: Scene, cnn: CnnFrame | None, refs: dict[str, np.ndarray]) -> dict:
    """One frame's canonical IoU and Dice per light: CNN against each reference, hull against truth."""
    row: dict = {}
    if cnn is None:
        return row
    for k, name in enumerate(scene.light_names):
        for key, ref in refs.items():
            row[f"{name}/cnn_vs_{key}_iou"] = float(iou(cnn.shadows[k], ref[k]))
            row[f"{name}/cnn_vs_{key}_dice"] = float(dice(cnn.shadows[k], ref[k]))
        if "hull" in refs and "truth" in refs:
            row[f"{name}/hull_vs_truth_iou"] = float(iou(refs["hull"][k], refs["truth"][k]))
    return row


def prefixed_root_errors(g, h, truth_g, truth_h, prefix: str) -> dict:
    """``{prefix}_g_err_cm`` (in the floor plane) and ``{prefix}_h_err_pct`` (reports.metrics.root_errors)."""
    errs = root_errors(g, h, truth_g, truth_h, Scene.up)
    return {f"{prefix}_{k}": float(v) for k, v in errs.items()}


def score_sequence(scene: Scene, hulls: dict[int, HullFrame], cnn: dict[int, CnnFrame]) -> dict:
    """The summary of ``scores.json``: per-frame rows, flicker per light, means (NaN-free)."""
    truth = scene.seq.truth
    rows, refs_by_frame = [], {}
    for f in scene.frames:
        hull = hulls.get(f)
        meshes = {}
        if hull is not None:
            meshes["hull"] = (hull.mesh.vertices, hull.mesh.faces)
        if truth is not None:
            meshes["truth"] = truth.mesh(f)
        refs = reference_shadows(scene, cnn[f], meshes) if f in cnn else {}
        refs_by_frame[f] = refs
        row = {"frame": f, "hull_ok": hull is not None, **score_frame(scene, cnn.get(f), refs)}
        if truth is not None:
            tg, th = truth.g(f), truth.h(f)
            if hull is not None:
                row.update(prefixed_root_errors(hull.g, hull.h, tg, th, "hull"))
            if f in cnn:
                row.update(prefixed_root_errors(cnn[f].canonical.g, cnn[f].canonical.h, tg, th, "cnn"))
        if f in cnn:
            row["cnn_ms"] = round(cnn[f].ms, 2)
        if hull is not None:
            row["hull_ms"] = hull.record["ms"]["total"]
        rows.append(row)
    return {"sequence": str(scene.seq.root), "camera": scene.mono, "hull_cameras": scene.hull_cameras,
            "lights": [list(s.position) for s in scene.lights], "light_names": scene.light_names,
            "frames": rows, "flicker": sequence_flicker(scene, cnn, refs_by_frame), "means": means(rows)}


def sequence_flicker(scene: Scene, cnn: dict[int, CnnFrame], refs_by_frame: dict) -> dict:
    """Mean flicker of the CNN and of the hull (both on the CNN's planes) per light, and the excess."""
    both = [f for f in scene.frames if f in cnn and "hull" in refs_by_frame.get(f, {})]
    if len(both) < 2:
        return {}
    res = {}
    for k, name in enumerate(scene.light_names):
        pred = np.stack([cnn[f].shadows[k] >= 0.5 for f in both])
        ref = np.stack([refs_by_frame[f]["hull"][k] for f in both])
        res[name] = {"cnn": _nanmean(flicker(pred)), "hull": _nanmean(flicker(ref)),
                     "excess": _nanmean(excess_flicker(pred, ref))}
    return res


def _nanmean(values) -> float:
    v = np.asarray(values, float)
    return float(np.nanmean(v)) if np.isfinite(v).any() else float("nan")


def means(rows) -> dict:
    """key -> mean over the rows that have a defined (non-NaN) float value for it."""
    keys = sorted({k for r in rows for k, v in r.items() if isinstance(v, float)})
    return {k: _nanmean([r[k] for r in rows if k in r]) for k in keys}


def scores_csv(rows) -> str:
    """The rows as CSV (undefined values are empty cells)."""
    keys = list(dict.fromkeys(k for r in rows for k in r))
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=keys)
    w.writeheader()
    w.writerows([{k: ("" if isinstance(v, float) and v != v else v) for k, v in r.items()} for r in rows])
    return buf.getvalue()
