"""``studio process --sweep``: the hull at other voxel resolutions and camera counts, and the render
modes against a high-sample Cycles render, for the speed against accuracy chart.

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
from reports.metrics import defined_mean, iou
from studio.console import info, progress
from studio.pipeline.hull_stage import HullConfig, HullFrame, hull_frame, hull_mesh, plan_hull
from studio.pipeline.render_stage import FrameShadows, RenderConfig, scene_layout
from studio.pipeline.scene import Scene
from studio.render.fast_check import compare_fast_to_cycles

SWEEP_FRAMES = 6
RESOLUTIONS = (64, 96, 128, 160)
CAMERA_COUNTS = (4, 6)
REFERENCE_SAMPLES = 256  # the Cycles render the render modes are scored against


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
    if truth is not None:
        ref = truth.mesh(hf.frame)
    else:
        m = hull_mesh(scene, ref_hulls[hf.frame])
        ref = (m.vertices, m.faces)
    vals = [iou(s, canonical_shadow(ref[0], ref[1], hf.canonical, L)) for s, L in zip(hf.shadows, scene.light_positions)]
    return defined_mean(vals)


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
                           "score": defined_mean(scores),
                           "frames": len(times)})
            info(f"sweep {label}: {points[-1]['seconds_per_frame']:.3f} s/frame, IoU {points[-1]['score']:.3f}")
    return points


def render_points(scene: Scene, cfg: RenderConfig, shadows: dict[int, FrameShadows],
                  reference_samples: int | None = None) -> list[dict]:
    """The render modes as points: seconds per frame against the PSNR (dB, linear, over the receivers
    outside the subject) to a ``reference_samples`` Cycles render, on the middle frame's CNN shadow.

    The layout is the render stage's (around the first frame); :func:`studio.render.fast_check.
    compare_fast_to_cycles` does the timing and the scoring.
    """
    import cv2

    reference_samples = reference_samples or REFERENCE_SAMPLES
    frames = [f for f in sorted(shadows) if "canonical" in shadows[f].gobos]
    if not frames or not scene.lights:
        return []
    f = frames[len(frames) // 2]
    camera = cfg.quality.render_camera(scene.seq.rig[scene.mono])
    layout = scene_layout(scene, cfg, shadows[min(shadows)], camera)
    mask = cv2.resize(scene.seq.mask(scene.mono, f).astype(np.uint8), camera.image_size,
                      interpolation=cv2.INTER_NEAREST)
    info(f"sweep: Cycles at {reference_samples} samples as the reference for the render modes (frame {f})")
    res = compare_fast_to_cycles(camera, layout, scene.lights, {f: {"hull": shadows[f].hull,
                                                                    "canonical": shadows[f].gobos["canonical"]}},
                                 {f: mask}, variants=("canonical",), preview=cfg.quality,
                                 reference_samples=reference_samples, supersample=(4,), indirect=("bounce",),
                                 repeats=1)["mean"]["canonical"]
    name = f"PSNR (dB) against Cycles at {reference_samples} samples"
    q = cfg.quality
    return [{"label": f"Cycles {q.name} ({q.samples} spp)", "group": "render", "score_name": name,
             "seconds_per_frame": res["cycles_preview"]["seconds"], "score": res["cycles_preview"]["psnr_linear"]},
            {"label": "fast (ray-cast shadows)", "group": "render", "score_name": name,
             "seconds_per_frame": res["fast_ss4_bounce"]["seconds"], "score": res["fast_ss4_bounce"]["psnr_linear"]}]
