"""``studio process SEQ_DIR``: the whole job on one calibrated sequence.

The scene is built once (:func:`studio.pipeline.scene.build_scene`: the floor, the
internal world, the lights, the cameras). The stages then hand in-memory records to
each other, and each writes its outputs into ``OUT`` (files are outputs, never the
hand-over):

1. ``recon/``   the multi-camera visual hull per frame, the ground-truth baseline
   (:mod:`studio.pipeline.hull_stage`).
2. ``cnn/``     the CNN's canonical shadow per frame and light, from the monocular
   camera's mask only, with baselines (a) and (b) beside it (:mod:`studio.pipeline.cnn_stage`);
   ``temporal/`` the CNN on a smoothed root track and each ``--temporal`` smoother
   (:mod:`studio.pipeline.temporal_stage`).
3. ``scores.json`` / ``scores.csv``  per-frame canonical IoU and Dice of the CNN against
   the hull (and against the truth on synthetic sequences), g and h errors, flicker,
   stage timings (:mod:`studio.pipeline.scores`).
4. ``render/``  Cycles renders of the monocular camera in the bunny-and-walls scene: no
   shadow, the hull's shadow, the CNN's gobo shadow (:mod:`studio.pipeline.render_stage`).

``scene.json`` records the scene: the transform from the calibration's frame to the
internal world, the floor and how it was found, the lights and the cameras.

**Resuming.** Run again on the same ``OUT``, the command updates it in place
(:class:`studio.pipeline.run_folder.RunFolder`): the hull, CNN and render stages reuse every
frame whose inputs are those of the earlier run's record (:mod:`studio.pipeline.resume`), and
redo the rest (a new mask, another light, another ``--resolution``); an interrupted run goes
on where it stopped. The sequence-level outputs (temporal smoothing, scores, videos, report)
are rebuilt from the per-frame results. ``--force`` redoes everything. Outputs of stages
this run does not run (``--no-render``, ``--no-report``) and of frames it does not process are
removed, so ``OUT`` holds one run's files.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from calib.fileio import write_json_atomic, write_text_atomic
from studio.canonical.predict import DEFAULT_WEIGHTS, ShadowPredictor
from studio.console import info, warn
from studio.interrupts import watched
from studio.pipeline.cnn_stage import Prediction, run_cnn_stage
from studio.pipeline.cluster import cluster_client
from studio.pipeline.flags import console_line, failure_flags
from studio.pipeline.hull_stage import HullConfig, HullFrame, MeshFile, run_hull_stage
from studio.pipeline.pool import FramePool
from studio.pipeline.render_stage import FrameShadows, RenderConfig, check_render, run_render_stage
from studio.pipeline.report_stage import REPORT_OUTPUTS, SideBySide, write_outputs
from studio.pipeline.resume import CACHE, Digest, FrameCache, code_digest, digest_of_file, folder_digest
from studio.pipeline.run_folder import RunFolder
from studio.pipeline.scene import Scene, SceneRequest, build_scene
from studio.pipeline.scores import References, light_mean, reference_name, score_sequence, scores_csv
from studio.pipeline.sweep import render_points, run_sweep
from studio.pipeline.temporal_stage import parse_specs, run_temporal_stage
from studio.render.presets import quality


@dataclass
class ProcessOptions:
    """What ``studio process`` does; see :class:`studio.commands.process.ProcessConfig` for help texts.

    ``scene.lights`` are in the calibration's frame and unit (None: the default key light).
    """

    scene: SceneRequest
    out: Path
    hull: HullConfig = field(default_factory=HullConfig)
    checkpoint: Path | None = None
    flip_average: bool = False
    fallback: str = "inflated"
    temporal: list[str] = field(default_factory=lambda: ["none"])
    render: bool = True
    render_mode: str = "cycles"
    report: bool = True
    sweep: bool = False
    preset: str = "preview"
    width: int | None = None
    samples: int | None = None
    workers: int = 0
    scheduler: str | None = None
    force: bool = False


def _load_predictor(checkpoint, flip: bool = False, fallback: str = "inflated"):
    if checkpoint is None and not DEFAULT_WEIGHTS.is_file():
        warn(f"no shipped CNN weights at {DEFAULT_WEIGHTS}: the CNN stage is skipped (pass --checkpoint)")
        return None
    return ShadowPredictor(checkpoint, flip=flip, fallback=fallback)


class _Timer:
    """Wall seconds per stage, and per frame; ``on_lap(name)`` hears of each stage done."""

    def __init__(self):
        self.seconds: dict[str, float] = {}
        self._t = time.perf_counter()
        self.on_lap = None

    def lap(self, name: str) -> None:
        now = time.perf_counter()
        self.seconds[name] = round(now - self._t, 3)
        self._t = now
        if self.on_lap is not None:
            self.on_lap(name)

    def summary(self, n_frames: int) -> dict:
        return {"stages_s": self.seconds,
                "per_frame_s": {k: round(v / max(n_frames, 1), 4) for k, v in self.seconds.items() if k != "scene"}}


def run_process(opts: ProcessOptions) -> dict:
    """Run the stages (module docstring); returns the summary written to ``scores.json``.

    The output folder is checked before any work and filled through a
    :class:`studio.pipeline.run_folder.RunFolder`: complete, or marked incomplete.
    """
    folder = RunFolder(opts.out, opts.force, resumable="studio process")
    folder.digest = inputs_digest(opts)
    earlier = folder.unchanged(folder.digest)
    if earlier is not None:
        return _unchanged(folder, earlier)
    timer = _Timer()
    predictor = _load_predictor(opts.checkpoint, opts.flip_average, opts.fallback)
    n = predictor.n if predictor else opts.hull.texture_size
    specs = parse_specs(opts.temporal)
    scene = build_scene(opts.scene)
    render_cfg = RenderConfig(quality(opts.preset, opts.width, opts.samples, None), texture_size=n,
                              mode=opts.render_mode,
                              variants=["none", "hull"] + (["canonical"] if predictor else [])
                              + (["temporal"] if predictor and specs else []))
    if opts.render:
        check_render(scene, render_cfg)
    with folder as out, cluster_client(opts.scheduler, opts.workers) as client:
        timer.on_lap = folder.done
        caches = {stage: FrameCache(out, stage, folder.reuse) for stage in PER_FRAME_STAGES}
        summary = _run_stages(opts, scene, predictor, specs, render_cfg, timer, out, caches,
                              FramePool(opts.workers, client))
        _say_reused(caches, len(scene.frames), folder.reuse)
    if opts.report:
        info(f"process: report in {folder.out / 'report.html'}")
    info(f"process: done; results in {folder.out}")
    return summary


PER_FRAME_STAGES = ("recon", "cnn", "render")  # each writes OUT/<stage>/ and keeps OUT/cache/<stage>/


def _say_reused(caches: dict[str, FrameCache], n_frames: int, reuse: bool) -> None:
    used = [c for c in caches.values() if c.reused or c.computed]
    if reuse and used:
        info(f"process: frames reused from the earlier run: {', '.join(f'{c.stage} {c.reused} of {n_frames}' for c in used)}"
             f" (frames redone: {', '.join(f'{c.stage} {c.computed}' for c in used)})")


def _remove_stale(out: Path, opts: ProcessOptions, scene: Scene, caches: dict[str, FrameCache], specs,
                  cnn: bool) -> None:
    """Remove what an earlier run in ``out`` wrote and this one does not: the records and files of
    frames not processed now, the outputs of stages not run now (``cnn``: whether the CNN ran), and the
    temporal and report stages', which it rebuilds."""
    import shutil

    ran = {"recon": True, "cnn": cnn, "render": opts.render}
    for stage, cache in caches.items():
        if ran[stage]:
            if stage != "render":  # the render stage prunes to the frames it renders
                cache.prune(scene.frames)
        else:
            for path in (out / stage, out / CACHE / stage):
                shutil.rmtree(path, ignore_errors=True)
    shutil.rmtree(out / "temporal", ignore_errors=True)  # sequence-level: rebuilt whole, if asked for
    for name in REPORT_OUTPUTS:  # sequence-level too: rebuilt whole, if asked for
        path = out / name
        shutil.rmtree(path, ignore_errors=True) if path.is_dir() else path.unlink(missing_ok=True)


def inputs_digest(opts: ProcessOptions) -> str:
    """A digest of everything a run's outputs are a function of: every file of the sequence folder,
    the calibration, the CNN weights, the options that change results, and the code. Equal digests
    give equal outputs (every stage is deterministic), so a rerun with the same one redoes nothing."""
    req = opts.scene
    files = [req.seq_dir, req.cameras, opts.checkpoint or DEFAULT_WEIGHTS]
    options = {k: v for k, v in vars(opts).items() if k not in ("out", "force", "workers", "scheduler")}
    return Digest().add(code_digest(*RUN_CODE), options,
                        [folder_digest(p, skip=[opts.out]) if p.is_dir() else digest_of_file(p)
                         for p in map(Path, filter(None, files)) if p.exists()]).hex()


RUN_CODE = ("calib", "recon", "temporal", "reports", "studio")


def _unchanged(folder: RunFolder, run: dict) -> dict:
    """The earlier run's summary, when its inputs are those of this run (nothing is redone or rewritten)."""
    from calib.fileio import read_json

    summary = read_json(folder.out / "scores.json")
    n = len(summary.get("frames", []))
    info(f"process: nothing changed since the run of {run.get('finished', '?')}: reused {n} of {n} frames "
         f"(frames redone: none), no file rewritten; results in {folder.out}")
    return summary


def _run_stages(opts: ProcessOptions, scene: Scene, predictor, specs: list[str], render_cfg: RenderConfig,
                timer: _Timer, out: Path, caches: dict[str, FrameCache], pool: FramePool) -> dict:
    """The stages of :func:`run_process`, writing into ``out``; returns the summary."""
    n = render_cfg.texture_size
    write_json_atomic(out / "scene.json", scene.to_dict())
    info(f"process: {len(scene.seq.names)} cameras ({len(scene.hull_cameras)} for the hull), "
         f"{len(scene.frames)} frames, monocular camera {scene.mono}, {len(scene.lights)} light(s), "
         f"canonical texture {n}x{n}")
    timer.lap("scene")
    hull_cfg = HullConfig(**{**vars(opts.hull), "texture_size": n})
    if opts.render and opts.render_mode == "fast":  # the fast renderer's ray caster pays per triangle
        hull_cfg = replace(hull_cfg, decimation_slack=1.0)
    hulls = run_hull_stage(scene, hull_cfg, out / "recon", pool, caches["recon"]).frames
    timer.lap("recon")
    preds = run_cnn_stage(scene, predictor, out / "cnn", caches["cnn"], pool) if predictor else {}
    _remove_stale(out, opts, scene, caches, specs, cnn=predictor is not None)
    timer.lap("cnn")
    if specs:
        run_temporal_stage(scene, predictor, preds, specs, out / "temporal")
        timer.lap("temporal")
    summary = score_sequence(scene, hulls, preds)
    summary["best_temporal"] = best_temporal(summary)
    summary["failure_flags"] = failure_flags(scene, hulls, preds, summary, predictor.path if predictor else None)
    if (line := console_line(summary["failure_flags"], len(scene.frames))) is not None:
        warn(line)
    timer.lap("scores")
    if opts.sweep:
        summary["sweep"] = run_sweep(scene, hull_cfg, hulls)
        timer.lap("sweep")
    _write_scores(out, summary, timer, len(scene.frames))
    for key, value in summary["means"].items():
        info(f"  mean {key}: {value:.4f}")
    side = None
    if opts.render:
        shadows = _frame_shadows(scene, hulls, preds, summary["best_temporal"])
        if summary["best_temporal"] is None:  # e.g. a single frame: nothing was smoothed
            render_cfg.variants = [v for v in render_cfg.variants if v != "temporal"]
        caches["render"].prune(shadows)  # e.g. a frame that no longer gives a hull
        run_render_stage(scene, render_cfg, shadows, out / "render", cache=caches["render"], pool=pool)
        side = SideBySide(scene, summary, out / "render", render_cfg.variants, sorted(shadows))
        timer.lap("render")
        if opts.sweep:
            with watched():  # Cycles and Blender again: an interrupt ends the run at once (studio.interrupts)
                summary["sweep"] = summary.get("sweep", []) + render_points(scene, render_cfg, shadows)
            timer.lap("sweep_render")
        _write_scores(out, summary, timer, len(scene.frames))
    if opts.report:
        write_outputs(scene, summary, preds, References(scene, hulls), side, out,
                      _settings(opts, render_cfg, specs), timer.seconds)
        timer.lap("report")
        _write_scores(out, summary, timer, len(scene.frames))
    return summary


def _settings(opts: ProcessOptions, render_cfg: RenderConfig, specs: list[str]) -> dict:
    return {"voxel grid R": opts.hull.resolution, "outside": opts.hull.outside,
            "checkpoint": str(opts.checkpoint or DEFAULT_WEIGHTS), "CNN flip averaging": opts.flip_average,
            "CNN fallback": opts.fallback,
            "temporal": ", ".join(specs) or "none",
            "render": (f"{opts.render_mode}, {render_cfg.quality.name}, {render_cfg.quality.samples} samples"
                       if opts.render else "off")}


def best_temporal(summary: dict) -> str | None:
    """The temporal method with the lowest canonical temporal error (mean over lights) among those
    whose mean IoU stays within 0.01 of the CNN's (against the truth where there is one, else the hull)."""
    methods = [m for m in summary["methods"] if m.startswith("cnn_")]
    if not methods:
        return None
    ref = reference_name(summary)
    base = light_mean(summary, "cnn", f"vs_{ref}_iou")
    ok = [m for m in methods if light_mean(summary, m, f"vs_{ref}_iou") >= base - 0.01] or methods
    return min(ok, key=lambda m: (np.nan_to_num(light_mean(summary, m, "temporal_err"), nan=np.inf), m))


def _frame_shadows(scene: Scene, hulls: dict[int, HullFrame], preds: dict[int, dict[str, Prediction]],
                   temporal: str | None) -> dict[int, FrameShadows]:
    """What the render stage needs per frame: the hull mesh, and the CNN's (and the best temporal
    method's) textures as written."""
    out = {}
    for f in scene.frames:
        if f not in hulls or (preds and f not in preds):
            continue
        gobos = {}
        for variant, method in (("canonical", "cnn"), ("temporal", temporal)):
            if f in preds and method in preds[f]:
                p = preds[f][method]
                gobos[variant] = (p.canonical, dict(zip(scene.light_names, p.textures())))
        hf = hulls[f]  # the mesh stays in its PLY until the render reads it
        hull = (hf.mesh.vertices, hf.mesh.faces) if hf.mesh is not None else MeshFile(hf.mesh_file, scene.to_world)
        out[f] = FrameShadows(hull, gobos, hull_digest=hf.digest)
    return out


def _write_scores(out: Path, summary: dict, timer: _Timer, n_frames: int) -> None:
    summary["timings"] = timer.summary(n_frames)
    summary["timings_s"] = timer.seconds
    write_json_atomic(out / "scores.json", summary)
    write_text_atomic(out / "scores.csv", scores_csv(summary["frames"]))
