"""Scoring the CNN on a synthetic studio sequence (characters it never saw, e.g. CesiumMan).

For every frame and every chosen camera, lights are placed as in training (App. C:
2-5 m from the subject, 1.75-3.5 m high) at camera-light angles spread over 0-180
degrees. The CNN predicts from that one camera's mask; the reference is the true mesh
(``truth/meshes``) rasterised on the prediction's own canonical frame (docs/design.md,
"Compare in one frame"). Baselines (a) and (b) are scored the same way on their own frame, the learned
root's, as in ``studio process`` (:func:`studio.canonical.root_net.learned_frame`). ``cnn_fallback`` is
what ``studio process`` renders by default: the CNN, except on a view whose mask shape is unusual, which
gets baseline (b)'s shadows on the CNN's frame (:mod:`studio.canonical.predict`, ``fallback``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from calib.errors import InputError
from calib.fileio import check_writable, write_image_atomic, write_json_atomic, write_text_atomic
from calib.plane import Plane
from recon.raster import rasterize_silhouette
from reports.charts import theta_chart as chart
from reports.metrics import binned_mean, defined_mean, dice, iou, root_errors, summarize
from reports.overlay import error_overlay
from studio.bench.eval_split import METHODS, set_torch_threads
from studio.canonical.baseline_inflate import inflated_shadow
from studio.canonical.baseline_planar import planar_shadow
from studio.canonical.canonicalize import canonical_mask
from studio.canonical.light_sampling import appc_lights, floor_azimuth_axes
from studio.canonical.ood import MaskShapeModel
from studio.canonical.predict import ShadowPredictor
from studio.canonical.root_net import learned_frame
from studio.console import info, progress
from studio.sequence import open_sequence

SEQUENCE_METHODS = METHODS + ("cnn_fallback",)


def sequence_lights(rng, g, camera_center, thetas, floor: Plane = Plane.floor()) -> np.ndarray:
    """(K, 3) world App. C lights around ``g`` (3,) world at camera-light angles ``thetas`` (K,)
    degrees from the camera at ``camera_center`` (3,) world, each on a random side."""
    e1, e2 = floor_azimuth_axes(floor.normal)
    d = np.asarray(camera_center, float) - g
    az_c = np.arctan2(d @ e2, d @ e1)
    out = []
    for th in thetas:
        az = az_c + np.radians(th) * rng.choice([-1.0, 1.0])
        out.append(appc_lights(rng, g, azimuth=az, floor=floor)[0])
    return np.array(out)


def evaluate_sequence(checkpoint, seq_dir, cameras=None, n_lights: int = 6, limit: int = 0, seed: int = 0,
                      device: str = "cpu", root: str | None = None) -> tuple[dict, list[dict]]:
    """Per-frame canonical IoU / Dice of the CNN and baselines (a) and (b) against the true mesh.

    Returns (result, examples): ``examples`` holds the middle frame's textures, one dict per
    camera and light with ``canon``, ``truth`` (both on the CNN's frame), every method's (N, N) shadow,
    and ``truth_baseline_a`` / ``truth_baseline_b`` on the baselines' frame. ``root``: "estimated" or
    "learned" to canonicalise the CNN's input by instead of the checkpoint's own root definition.
    """
    seq = open_sequence(seq_dir)
    if seq.truth is None:
        raise InputError(f"{seq_dir}: no truth/ folder, so there is no true mesh to score against")
    floor = seq.rig.floor_or_default()
    predictor = ShadowPredictor(checkpoint, device=device)
    if root is not None:
        if root not in ("estimated", "learned"):
            raise InputError(f"{seq_dir}: a sequence is scored on the estimated or the learned root, not the {root} one")
        predictor.root = root
    shape = MaskShapeModel.beside(predictor.path)
    names = list(cameras) if cameras else seq.names
    frames = [f for f in seq.frames if seq.truth.has_mesh(f)][: limit or None]
    rng = np.random.default_rng(seed)
    thetas = (np.arange(n_lights) + 0.5) * 180.0 / n_lights
    rows, examples = [], []
    for f in progress(frames, total=len(frames), description=f"scoring {seq.root.name}"):
        verts, faces = seq.truth.mesh(f)
        for name in names:
            cam = seq.camera(name)
            mask = seq.mask(name, f)
            if not mask.any():
                continue
            lights = sequence_lights(rng, seq.truth.g(f), cam.center, thetas, floor)
            source = f"{name} frame {f}"
            pred = predictor.predict(mask, cam, lights, floor=seq.rig.floor, source=source)
            base = learned_frame(mask, cam, pred.frame, predictor.root, seq.rig.floor, source)  # as studio process
            canon = canonical_mask(mask, cam, base)
            subject = root_errors(pred.frame.g, pred.frame.h, seq.truth.g(f), seq.truth.h(f), floor.normal)
            unusual = shape is not None and shape.unusual(pred.canonical_mask) is not None
            for k, L in enumerate(lights):
                ref = rasterize_silhouette(verts, faces, pred.frame.camera(L))
                ref_b = ref if base is pred.frame else rasterize_silhouette(verts, faces, base.camera(L))
                shadows = {"cnn": pred.shadows[k], "baseline_a": planar_shadow(mask, cam, base, L),
                           "baseline_b": inflated_shadow(canon, cam.center, base, L)}
                shadows["cnn_fallback"] = (inflated_shadow(pred.canonical_mask, cam.center, pred.frame, L)
                                           if unusual else shadows["cnn"])
                refs = {"cnn": ref, "baseline_a": ref_b, "baseline_b": ref_b, "cnn_fallback": ref}
                row = {"frame": f, "camera": name, "theta": float(pred.theta[k]), "unusual": unusual, **subject}
                for method, shadow in shadows.items():
                    row.update({f"{method}_iou": iou(shadow, refs[method]), f"{method}_dice": dice(shadow, refs[method])})
                rows.append(row)
                if f == frames[len(frames) // 2]:
                    examples.append({**row, "canon": canonical_mask(mask, cam, pred.frame), "truth": ref, **shadows,
                                     **{f"truth_{m}": refs[m] for m in ("baseline_a", "baseline_b")}})
    if not rows:
        raise InputError(f"{seq_dir}: no frame with both a mask and a true mesh to score")
    keys = tuple(k for k in rows[0] if k.endswith(("_iou", "_dice")))
    per_frame = {k: [defined_mean([r[k] for r in rows if r["frame"] == f]) for f in frames] for k in keys}
    views = list({(r["frame"], r["camera"]): r for r in rows}.values())  # one per view, for g and h
    subject = {"g_err_cm": summarize([r["g_err_cm"] for r in views]),
               "h_err_pct": summarize([r["h_err_pct"] for r in views]),
               "g_err_cm_by_camera": {c: summarize([r["g_err_cm"] for r in views if r["camera"] == c])
                                      for c in names},
               "unusual_views": int(sum(r["unusual"] for r in views)), "views": len(views)}
    return {"sequence": str(seq_dir), "character": seq.truth.character, "motion": seq.truth.motion,
            "checkpoint": str(predictor.path), "root": predictor.root, "cameras": names, "n_frames": len(frames),
            "summary_over_frames": {k: summarize(v) for k, v in per_frame.items()}, "subject": subject,
            "rows": rows}, examples


def example_grid(examples: list[dict], path, methods=METHODS):
    """A PNG: per camera and light, the canonical mask, then each method over the truth
    (:func:`reports.overlay.error_overlay`)."""
    rows = []
    for e in examples:
        tiles = [np.repeat((np.asarray(e["canon"]) >= 0.5).astype(np.uint8)[..., None] * 255, 3, -1)]
        tiles += [error_overlay(e[m], e.get(f"truth_{m}", e["truth"])) for m in methods]
        rows.append(np.concatenate([np.pad(t, ((1, 1), (1, 1), (0, 0)), constant_values=128) for t in tiles], 1))
    return write_image_atomic(path, np.concatenate(rows, 0))


def theta_chart(result: dict, path, n_bins: int, methods=SEQUENCE_METHODS):
    """IoU@0.5 against the camera-light angle, ``n_bins`` bins over 0-180 degrees, one line per method."""
    rows = result["rows"]
    edges = np.linspace(0, 180, n_bins + 1)
    theta = [r["theta"] for r in rows]
    series = {}
    for m in methods:
        b = binned_mean([r[f"{m}_iou"] for r in rows], theta, edges)
        series[m] = (b["mean"], b["std"])
    title = f"{result['character']}: {result['n_frames']} frames, cameras {', '.join(result['cameras'])}"
    return chart((edges[:-1] + edges[1:]) / 2, series, path, "IoU @ 0.5", title)


def markdown_report(r: dict, n_lights: int) -> str:
    """eval_sequence.md: the IoU and Dice table per method and the subject's g and h errors."""
    s = r["summary_over_frames"]
    lines = [f"# Canonical shadows on {r['character']} ({r['motion']}), {r['n_frames']} frames, "
             f"cameras {', '.join(r['cameras'])}, {n_lights} lights per frame", "",
             "| method | IoU@0.5 (mean ± std over frames) | Dice@0.5 |", "|---|---|---|"]
    for m in SEQUENCE_METHODS:
        lines.append(f"| {m} | {s[m + '_iou']['mean']:.3f} ± {s[m + '_iou']['std']:.3f} | "
                     f"{s[m + '_dice']['mean']:.3f} ± {s[m + '_dice']['std']:.3f} |")
    g, h = r["subject"]["g_err_cm"], r["subject"]["h_err_pct"]
    by_cam = ", ".join(f"{c} {v['mean']:.1f}" for c, v in r["subject"]["g_err_cm_by_camera"].items())
    lines += ["", f"Subject from one camera ({r.get('root', 'estimated')} root): g error {g['mean']:.1f} ± {g['std']:.1f} cm (by camera: {by_cam}), "
              f"|h error| {h['mean']:.1f} ± {h['std']:.1f} %."]
    sub = r["subject"]
    lines += ["", f"cnn_fallback: the CNN, with baseline (b) on the {sub['unusual_views']} of {sub['views']} views "
              "whose mask shape is unusual (what studio process renders by default)."]
    lines += ["", "`theta_iou.png`: IoU against the camera-light angle. `examples.png`: the middle frame, one row "
              "per camera and light: the canonical mask, then cnn, baseline_a and baseline_b over the truth "
              "(white both, red missed, cyan spurious)."]
    return "\n".join(lines)


def run_eval_sequence(checkpoint, seq_dir, out, cameras=None, n_lights: int = 6, limit: int = 0,
                      device: str = "cpu", threads: int = 2, force: bool = False, root: str | None = None) -> dict:
    """``studio eval`` on a synthetic sequence: eval_sequence.json, eval_sequence.md, theta_iou.png and
    examples.png in ``out``."""
    set_torch_threads(threads)
    out = Path(out)
    js, md = out / "eval_sequence.json", out / "eval_sequence.md"
    chart_path, grid = out / "theta_iou.png", out / "examples.png"
    for p in (js, md, chart_path, grid):
        check_writable(p, force)
    r, examples = evaluate_sequence(checkpoint, seq_dir, cameras or None, n_lights, limit=limit, device=device,
                                    root=root)
    report = markdown_report(r, n_lights)
    write_json_atomic(js, r)
    write_text_atomic(md, report + "\n")
    theta_chart(r, chart_path, n_lights)
    example_grid(examples, grid)
    info(report)
    info(f"wrote {js}, {md}, {chart_path}, {grid}")
    return r
