"""``studio stress SEQ_DIR``: every sweep of :mod:`studio.bench.stress.sweeps` on one sequence.

The sweeps run on ``frames`` consecutive frames from the middle of the sequence (4 with
``--quick``, 12 otherwise) and its hull at a coarser grid with ``--quick`` (R = 64, against 128).
Levels with the same inputs are evaluated once (each sweep's clean point is the same run). The
light sweeps share one evaluation, with two lights per level (either side of the camera). The
pose and body sweeps synthesise small sequences of other characters into ``OUT/sequences/``,
with the sequence's camera count and image size, and score them against their own truth.

Writes ``OUT/stress.json`` (every level's per-method means, the failure table and the raw
rows), ``OUT/charts/<sweep>.png``, ``OUT/failures.md`` and ``OUT/report.html``
(:mod:`studio.bench.stress.report`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from calib.fileio import write_json_atomic
from studio.bench.stress.evaluate import Context, evaluate, perturbed_scene, reference_of
from studio.bench.stress.sweeps import BODIES, METHODS, Level, Sweep, all_sweeps, choose
from studio.console import info, progress, quiet
from studio.pipeline.hull_stage import HullConfig, run_hull_stage
from studio.pipeline.pool import FramePool
from studio.pipeline.run_folder import RunFolder
from studio.pipeline.scene import Scene, SceneRequest, build_scene
from studio.render.lights import LightSpec

BASE_DISTANCE, BASE_ELEVATION = 3.5, 30.0  # metres from the body centre, degrees: the light sweeps' fixed values
BASE_THETA = 60.0  # degrees: the elevation and distance sweeps' camera-light angle


@dataclass
class StressOptions:
    """What ``studio stress`` does; help texts in :class:`studio.commands.stress.StressConfig`."""

    seq_dir: Path
    out: Path
    cameras: Path | None = None
    camera: str | None = None
    sweeps: list[str] | None = None
    quick: bool = False
    frames: int = 0
    resolution: int = 0
    checkpoint: Path | None = None
    seed: int = 0
    workers: int = 0
    force: bool = False

    @property
    def n_frames(self) -> int:
        return self.frames or (4 if self.quick else 12)

    @property
    def grid(self) -> int:
        return self.resolution or (64 if self.quick else 128)


def middle_frames(frames: list[int], n: int) -> list[int]:
    """``n`` consecutive frames from the middle of ``frames`` (all of them if there are fewer)."""
    if len(frames) <= n:
        return list(frames)
    start = (len(frames) - n) // 2
    return list(frames[start:start + n])


def make_context(scene: Scene, predictor, opts: StressOptions) -> Context:
    """The clean scene on the sweeps' frames, and its clean hulls (meshes kept in memory)."""
    scene = replace(scene, frames=middle_frames(scene.frames, opts.n_frames))
    cfg = HullConfig(resolution=opts.grid, texture_size=predictor.n)
    pool = FramePool(opts.workers)
    hulls = run_hull_stage(scene, cfg, None, pool).frames
    return Context(scene, predictor, cfg, hulls, pool, opts.seed)


def _key(level: Level, n_hull: int):
    n = None if level.n_cameras in (None, n_hull) else level.n_cameras
    return (level.mask, level.camera, level.which if level.camera else None, n, level.body)


def _lights_around(g, camera_center, levels: list[Level], h: float) -> list[LightSpec]:
    """Two lights per light level (either side of the camera at ``camera_center`` (3,) world), internal
    world, around the body centre above ``g`` (3,) world of a subject ``h`` metres tall: ``theta`` turns
    the light from the camera's azimuth at the base distance and elevation; ``elevation`` and
    ``distance`` change one of those at ``BASE_THETA``."""
    centre = np.array([g[0], g[1], 0.5 * h])
    d = np.array([camera_center[0] - g[0], camera_center[1] - g[1]])
    az_cam = np.arctan2(d[1], d[0])
    out = []
    for i, lv in enumerate(levels):
        kind, value = lv.light
        theta, elev, dist = BASE_THETA, BASE_ELEVATION, BASE_DISTANCE
        if kind == "theta":
            theta = value
        elif kind == "elevation":
            elev = value
        else:
            dist = value
        for side, sign in (("a", 1.0), ("b", -1.0)):
            az = az_cam + sign * np.radians(theta)
            e = np.radians(elev)
            pos = centre + dist * np.array([np.cos(e) * np.cos(az), np.cos(e) * np.sin(az), np.sin(e)])
            out.append(LightSpec(tuple(float(v) for v in pos), name=f"s{i}{side}"))
    return out


def light_rows(ctx: Context, levels: list[Level]) -> dict[int, list[dict]]:
    """Level index (in ``levels``) -> its rows, from one evaluation with every level's two lights."""
    scene = ctx.scene
    if scene.seq.truth is not None:
        g = np.mean([scene.seq.truth.g(f) for f in scene.frames], 0)
        h = float(np.mean([scene.seq.truth.h(f) for f in scene.frames]))
    else:
        g = np.mean([hf.g for hf in ctx.clean_hulls.values()], 0)
        h = float(np.mean([hf.h for hf in ctx.clean_hulls.values()]))
    lights = _lights_around(g, scene.seq.rig[scene.mono].center, levels, h)
    rows = evaluate(ctx, scene.with_lights(lights), METHODS)
    return {i: [r for r in rows if r["light"] in (f"s{i}a", f"s{i}b")]
            for i in range(len(levels))}


def body_context(name: str, ctx: Context, predictor, opts: StressOptions, folder: Path) -> Context:
    """The clean context of the synthetic body ``name`` (:data:`BODIES`), synthesised into ``folder``."""
    from studio.bench.stress.bodies import write_body_sequence

    base = ctx.scene.seq.rig[ctx.scene.mono]
    seq_dir = folder / name
    if not (seq_dir / "sequence.json").is_file():
        write_body_sequence(seq_dir, *BODIES[name], frames=opts.n_frames, cameras=len(ctx.scene.hull_cameras),
                            image_size=base.image_size, seed=opts.seed)
    scene = build_scene(SceneRequest(seq_dir=seq_dir))
    return make_context(scene, predictor, opts)


def summarise(rows: list[dict], methods) -> dict:
    """method -> {iou (mean over frames and lights; failures count 0), iou_std, temporal_err, failed, n}."""
    out = {}
    for m in methods:
        mine = [r for r in rows if r["method"] == m]
        iou = np.array([np.nan if r["iou"] is None else r["iou"] for r in mine], float)
        te = np.array([np.nan if r["temporal_err"] is None else r["temporal_err"] for r in mine], float)
        ok = np.isfinite(iou)
        out[m] = {"iou": float(iou[ok].mean()) if ok.any() else None,
                  "iou_std": float(iou[ok].std()) if ok.any() else None,
                  "temporal_err": float(np.nanmean(te)) if np.isfinite(te).any() else None,
                  "failed": int(sum(r["failed"] for r in mine)), "n": len(mine)}
    return out


def _label(level: Level, rows: list[dict]) -> str:
    """The level's label; a dropout level's also says its layout: the distinct silhouette directions its
    cameras give (:func:`recon.diagnose.silhouette_directions`, the median over frames). A staggered
    ring of up to 8 gives one per camera; an even ring of an even number, half as many."""
    dirs = [r["directions"] for r in rows if r["method"] == "hull" and "directions" in r]
    if level.n_cameras is None or not dirs:
        return level.label
    return f"{level.label}, {int(np.median(dirs))} directions"


def run_sweeps(ctx: Context, sweeps: list[Sweep], predictor, opts: StressOptions, out: Path) -> list[dict]:
    """Every level of ``sweeps`` -> the sweeps' results (levels with their per-method summaries and rows)."""
    n_hull = len(ctx.scene.hull_cameras)
    light_levels = [lv for s in sweeps for lv in s.levels if lv.light is not None]
    todo = [(s, lv) for s in sweeps for lv in s.levels if lv.light is None]
    cache: dict = {}
    bodies: dict[str, Context] = {}
    if light_levels:
        t = time.perf_counter()
        with quiet():
            by_light = light_rows(ctx, light_levels)
        per = (time.perf_counter() - t) / len(light_levels)
        for i, lv in enumerate(light_levels):
            cache[("light", lv.light)] = (by_light[i], per)
    for s, lv in progress(todo, total=len(todo), description="stress levels"):
        key = _key(lv, n_hull)
        if key in cache:
            continue
        t = time.perf_counter()
        with quiet():
            if lv.body is not None:
                if lv.body not in bodies:
                    bodies[lv.body] = body_context(lv.body, ctx, predictor, opts, out / "sequences")
                bctx = bodies[lv.body]
                rows = evaluate(bctx, bctx.scene, s.methods)
            else:
                rows = evaluate(ctx, perturbed_scene(ctx, lv), s.methods)
        cache[key] = (rows, time.perf_counter() - t)
    results = []
    for s in sweeps:
        levels = []
        for lv in s.levels:
            rows, seconds = cache[("light", lv.light) if lv.light is not None else _key(lv, n_hull)]
            levels.append({"x": lv.x, "label": _label(lv, rows), "seconds": round(seconds, 2),
                           "methods": summarise(rows, s.methods),
                           "rows": [r for r in rows if r["method"] in s.methods]})
        results.append({"name": s.name, "title": s.title, "xlabel": s.xlabel, "categorical": s.categorical,
                        "methods": list(s.methods), "levels": levels})
    return results


def run_stress(opts: StressOptions) -> dict:
    """Run the sweeps and write the outputs (module docstring); returns stress.json's content."""
    from studio.bench.stress.report import write_outputs
    from studio.canonical.predict import ShadowPredictor

    t0 = time.perf_counter()
    folder = RunFolder(opts.out, opts.force)
    predictor = ShadowPredictor(opts.checkpoint)
    scene = build_scene(SceneRequest(seq_dir=opts.seq_dir, cameras=opts.cameras, camera=opts.camera))
    sweeps = choose(all_sweeps(len(scene.hull_cameras), opts.quick), opts.sweeps)
    with folder as out:
        ctx = make_context(scene, predictor, opts)
        info(f"stress: {len(sweeps)} sweeps on frames {ctx.scene.frames[0]}-{ctx.scene.frames[-1]} of "
             f"{scene.seq.root.name} (monocular camera {scene.mono}, {len(scene.hull_cameras)} hull cameras, "
             f"hull grid {opts.grid}^3, against the {reference_of(scene)})")
        results = run_sweeps(ctx, sweeps, predictor, opts, out)
        folder.done("sweeps")
        doc = {"sequence": str(opts.seq_dir), "reference": reference_of(scene), "quick": opts.quick,
               "frames": ctx.scene.frames, "camera": scene.mono, "hull_cameras": scene.hull_cameras,
               "grid": opts.grid, "checkpoint": str(predictor.path), "seed": opts.seed, "sweeps": results}
        write_outputs(doc, out, t0)
        write_json_atomic(out / "stress.json", doc, force=True)
    info(f"stress: done in {doc['seconds']:.0f} s; report in {folder.out / 'report.html'}")
    return doc
