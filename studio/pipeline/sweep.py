"""``studio process --sweep``: the hull at other voxel resolutions and camera counts, for the speed
against accuracy chart.

On up to ``SWEEP_FRAMES`` evenly spaced frames, each setting's hull is built in memory
(:func:`studio.pipeline.hull_stage.hull_frame`) and scored: its canonical shadow on its own
plane against the truth's on the same plane (synthetic sequences), or, without a truth,
against the run's own hull on the same plane. Each setting becomes one point:
``{"label", "group": "hull", "seconds_per_frame", "score"}`` (median time, mean IoU).
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from calib.errors import InputError
from recon.shadow import canonical_shadow
from reports.metrics import iou
from studio.console import info, progress
from studio.pipeline.hull_stage import HullConfig, HullFrame, hull_frame, plan_hull
from studio.pipeline.scene import Scene

SWEEP_FRAMES = 6
RESOLUTIONS = (64, 96, 128, 160)
CAMERA_COUNTS = (4, 6)


def camera_subset(names: list[str], k: int) -> list[str]:
    """``k`` of the hull's cameras, spread evenly over the calibration order (a ring stays a ring)."""
    idx = np.unique(np.round(np.linspace(0, len(names), k, endpoint=False)).astype(int))
    return [names[i] for i in idx]


def settings(scene: Scene, cfg: HullConfig) -> list[tuple[str, Scene, HullConfig]]:
    """(label, scene, hull config) for every setting of the sweep but the run's own."""
    out = [(f"hull R={r}", scene, replace(cfg, resolution=r)) for r in RESOLUTIONS if r != cfg.resolution]
    n = len(scene.hull_cameras)
    out += [(f"hull {k} cams", replace(scene, hull_cameras=camera_subset(scene.hull_cameras, k)), cfg)
            for k in CAMERA_COUNTS if k < n]
    return out


def _score(scene: Scene, hf: HullFrame, ref_hulls: dict[int, HullFrame]) -> float:
    """Mean IoU over lights of ``hf``'s canonical shadows against the truth's (or the run's hull's)."""
    truth = scene.seq.truth
    ref = truth.mesh(hf.frame) if truth is not None else (ref_hulls[hf.frame].mesh.vertices,
                                                           ref_hulls[hf.frame].mesh.faces)
    vals = [iou(s, canonical_shadow(ref[0], ref[1], hf.canonical, L)) for s, L in zip(hf.shadows, scene.light_positions)]
    return float(np.nanmean(vals)) if np.isfinite(vals).any() else float("nan")


def run_sweep(scene: Scene, cfg: HullConfig, hulls: dict[int, HullFrame]) -> list[dict]:
    """The sweep's points (module docstring); the run's own hull is a point too."""
    frames = [f for f in scene.frames if f in hulls]
    frames = [frames[i] for i in np.unique(np.linspace(0, len(frames) - 1, min(SWEEP_FRAMES, len(frames))).astype(int))]
    points = []
    runs = [(f"hull R={cfg.resolution} (this run)", scene, cfg)] + settings(scene, cfg)
    for label, sc, c in progress(runs, total=len(runs), description="speed/accuracy sweep"):
        plan = plan_hull(sc, c)
        times, scores = [], []
        for f in frames:
            masks = [sc.seq.mask(n, f) for n in sc.hull_cameras]
            t0 = time.perf_counter()
            try:
                hf = hull_frame(sc, plan, f, masks)
            except InputError:
                continue
            times.append(time.perf_counter() - t0)
            scores.append(_score(sc, hf, hulls))
        if times:
            points.append({"label": label, "group": "hull", "seconds_per_frame": float(np.median(times)),
                           "score": float(np.nanmean(scores)) if np.isfinite(scores).any() else float("nan"),
                           "frames": len(times)})
            info(f"sweep {label}: {points[-1]['seconds_per_frame']:.3f} s/frame, IoU {points[-1]['score']:.3f}")
    return points
