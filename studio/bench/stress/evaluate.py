"""One level of a ``studio stress`` sweep: run every method on the perturbed input and score it.

The methods are those of ``studio process`` (:data:`studio.bench.stress.sweeps.METHODS`): the
visual hull from the (perturbed) hull cameras, and from the monocular camera the CNN, the CNN on
a smoothed root track with a median smoother (``cnn_temporal``), and baselines (a) and (b). They
run through the pipeline's own stage functions on a perturbed copy of the scene
(:meth:`studio.sequence.loader.Sequence.perturbed`) and are scored by
:func:`studio.pipeline.scores.score_sequence` against the clean world: the synthetic truth where
there is one, else the clean input's hull. The temporal error is measured against the clean hull.

A method that gives nothing on a frame (no hull from the perturbed masks, an emptied mask) scores
IoU 0 there, counted in ``failed``: a method that fails is not left out of its mean.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, replace

import numpy as np

from calib.errors import InputError
from studio.bench.stress import perturb
from studio.bench.stress.sweeps import MONOCULAR, Level
from studio.pipeline.cnn_stage import Prediction, cnn_frame
from studio.pipeline.hull_stage import HullConfig, HullFrame, run_hull_stage
from studio.pipeline.pool import FramePool
from studio.pipeline.scene import Scene
from studio.pipeline.scores import score_sequence
from studio.pipeline.sweep import camera_subset
from studio.pipeline.temporal_stage import method_name, run_temporal_stage

TEMPORAL = "median:window=5"  # the CNN + temporal method's smoother
HULL = "visual_hull"          # the hull's method key in the scores (``hull_*`` keys are the reference's)


@dataclass
class Context:
    """What every level of one sequence shares.

    Attributes:
        scene: the clean scene (internal world), restricted to the frames the sweeps use.
        predictor: the loaded CNN.
        hull: the hull's settings (resolution, texture size).
        clean_hulls: frame -> the clean input's :class:`HullFrame` (meshes kept): the reference
            without a truth, and the temporal error's reference.
        pool: where the hull frames run.
        seed: the perturbations' seed.
    """

    scene: Scene
    predictor: object
    hull: HullConfig
    clean_hulls: dict[int, HullFrame]
    pool: FramePool
    seed: int = 0


class MaskFilter:
    """A mask perturbation ``(kind, amount)`` as a :meth:`Sequence.perturbed` filter, seeded per camera and frame."""

    def __init__(self, kind: str, amount: float, seed: int):
        self.kind, self.amount, self.seed = kind, amount, seed

    def __call__(self, name: str, frame: int, mask: np.ndarray) -> np.ndarray:
        rng = np.random.default_rng([self.seed, zlib.crc32(name.encode()), frame])
        if self.kind == "erode_dilate":
            return perturb.erode_dilate(mask, int(self.amount))
        if self.kind == "holes":
            return perturb.holes(mask, self.amount, rng)
        if self.kind == "ragged":
            return perturb.ragged(mask, self.amount, rng)
        if self.kind == "cut_limb":
            return perturb.cut_limb(mask, self.amount)
        raise ValueError(f"unknown mask perturbation {self.kind!r}")


def _perturbed_camera(camera, kind: str, amount: float, rng):
    if kind == "rotated":
        return perturb.rotated(camera, amount, rng)
    if kind == "translated":
        return perturb.translated(camera, amount, rng)
    if kind == "focal":
        return perturb.focal_scaled(camera, amount)
    raise ValueError(f"unknown camera perturbation {kind!r}")


def perturbed_scene(ctx: Context, level: Level) -> Scene:
    """The clean scene with ``level``'s masks, cameras and hull cameras (its lights are the caller's)."""
    scene, seq = ctx.scene, ctx.scene.seq
    cameras = None
    if level.camera is not None:
        kind, amount = level.camera
        names = [scene.mono] if level.which == "one" else seq.names
        cameras = {n: _perturbed_camera(seq.rig[n], kind, amount,
                                        np.random.default_rng([ctx.seed, zlib.crc32(n.encode())])) for n in names}
    mask_filter = MaskFilter(*level.mask, ctx.seed) if level.mask is not None else None
    hull_cameras = scene.hull_cameras
    if level.n_cameras is not None:
        hull_cameras = camera_subset(scene.hull_cameras, level.n_cameras)
    if cameras is None and mask_filter is None:
        return replace(scene, hull_cameras=hull_cameras)
    return replace(scene, seq=seq.perturbed(cameras, mask_filter), hull_cameras=hull_cameras)


def hull_predictions(scene: Scene, cfg: HullConfig, pool: FramePool) -> dict[int, tuple[Prediction, HullFrame]]:
    """frame -> (the hull's canonical shadows as a :class:`Prediction` on the hull's own plane, its
    :class:`HullFrame`); nothing for a frame without a hull."""
    try:
        hulls = run_hull_stage(scene, cfg, None, pool).frames
    except InputError:  # no frame gave a hull: every frame fails
        return {}
    return {f: (Prediction(h.canonical, h.shadows.astype(np.float32), float(h.record["ms"]["total"])), h)
            for f, h in hulls.items()}


def monocular_predictions(scene: Scene, predictor) -> dict[int, dict[str, Prediction]]:
    """frame -> method -> Prediction for the CNN, the baselines and ``cnn_temporal`` (frames whose
    monocular mask gives no prediction are left out)."""
    preds = {}
    for f in scene.frames:
        try:
            preds[f] = cnn_frame(scene, predictor, f)
        except InputError:
            continue
    if len(preds) >= 2:
        run_temporal_stage(replace(scene, frames=sorted(preds)), predictor, preds, [TEMPORAL])
        name = method_name(TEMPORAL)
        for p in preds.values():
            p["cnn_temporal"] = p.pop(name)
            p.pop("cnn_track", None)
    return preds


def evaluate(ctx: Context, scene: Scene, methods) -> list[dict]:
    """Rows ``{frame, light, method, iou, temporal_err, failed}`` of ``methods`` on ``scene`` (one per
    frame, light and method), scored against the clean world (module docstring); the hull's rows also
    hold its camera diagnostics (``seeing``, ``directions``, ``coverage_min``) for the failure flags."""
    preds: dict[int, dict[str, Prediction]] = {f: {} for f in scene.frames}
    diagnostics = {}
    if "hull" in methods:
        for f, (p, hf) in hull_predictions(scene, ctx.hull, ctx.pool).items():
            preds[f][HULL] = p
            diagnostics[f] = {k: hf.record[k] for k in ("seeing", "directions")}
            cover = {n: v for n, v in hf.record["coverage"].items() if v == v}
            worst = min(cover, key=cover.get) if cover else None
            diagnostics[f].update(coverage_min=cover.get(worst), worst_camera=worst)
    if any(m in MONOCULAR for m in methods):
        for f, p in monocular_predictions(scene, ctx.predictor).items():
            preds[f].update({m: v for m, v in p.items() if m in methods})
    summary = score_sequence(scene, ctx.clean_hulls, {f: p for f, p in preds.items() if p})
    ref = reference_of(scene)
    rows = []
    by_frame = {r["frame"]: r for r in summary["frames"]}
    for f in scene.frames:
        row = by_frame.get(f, {})
        for light in scene.light_names:
            for m in methods:
                key = HULL if m == "hull" else m
                iou = row.get(f"{light}/{key}_vs_{ref}_iou")
                failed = key not in preds[f]
                rows.append({"frame": f, "light": light, "method": m,
                             "iou": 0.0 if failed else iou, "failed": failed,
                             "temporal_err": row.get(f"{light}/{key}_temporal_err"),
                             **(diagnostics.get(f, {}) if m == "hull" else {})})
    return rows


def reference_of(scene: Scene) -> str:
    """What the levels are scored against: ``truth`` or ``hull`` (the clean input's)."""
    return "truth" if scene.seq.truth is not None else "hull"
