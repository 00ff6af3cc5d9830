"""``studio process SEQ_DIR``: the whole job on one calibrated sequence.

Stages, each writing into ``OUT``:

1. ``recon/``   the multi-camera visual hull per frame (the ground-truth baseline):
   meshes, g and h, and the hull's canonical shadows (``studio recon``).
2. ``cnn/``     the monocular CNN's canonical shadow per frame and light, from one camera's
   mask only (``studio.pipeline.cnn_stage``).
3. ``scores.json`` / ``scores.csv``  per-frame canonical IoU and Dice of the CNN against the
   hull (and against the truth on synthetic sequences), g and h errors, flicker, timings.
4. ``render/``  Cycles renders of the monocular camera in the bunny-and-walls scene: no
   shadow, the hull's shadow, the CNN's gobo shadow, with the subject composited on top
   (``studio render sequence``).
"""

from __future__ import annotations

import csv
import io
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from calib.errors import InputError
from calib.fileio import check_writable, write_json_atomic, write_text_atomic


@dataclass
class ProcessOptions:
    """What ``studio process`` does; see :class:`studio.commands.process.ProcessConfig` for help texts."""

    seq_dir: Path
    out: Path
    cameras: Path | None = None
    camera: str | None = None
    lights: np.ndarray | None = None          # (K, 3) world, or None for the default key light
    checkpoint: Path | None = None
    resolution: int = 128
    frames: list[int] | None = None
    render: bool = True
    preset: str = "preview"
    width: int | None = None
    samples: int | None = None
    force: bool = False
    timings: dict[str, float] = field(default_factory=dict)


def choose_camera(seq, requested: str | None) -> str:
    """The monocular camera: the requested one, else the first with RGB frames, else the first."""
    if requested is not None:
        seq.camera(requested)  # validates the name
        return requested
    with_rgb = [n for n in seq.names if seq.has_images(n)]
    return (with_rgb or seq.names)[0]


def _light_names(k: int) -> list[str]:
    return ["key"] if k == 1 else [f"light{i:02d}" for i in range(k)]


def _load_predictor(opts: ProcessOptions):
    from studio.canonical.predict import DEFAULT_WEIGHTS, ShadowPredictor
    from studio.console import warn

    if opts.checkpoint is None and not DEFAULT_WEIGHTS.is_file():
        warn(f"no shipped CNN weights at {DEFAULT_WEIGHTS}: the CNN stage is skipped (pass --checkpoint)")
        return None
    return ShadowPredictor(opts.checkpoint)


def _stage(opts: ProcessOptions, name: str, t0: float) -> None:
    opts.timings[name] = round(time.perf_counter() - t0, 3)


def run_process(opts: ProcessOptions) -> dict:
    """Run the four stages (module docstring); returns the summary written to ``scores.json``."""
    from studio.console import info
    from studio.sequence import open_sequence

    out = check_writable(opts.out, opts.force)
    seq = open_sequence(opts.seq_dir, opts.cameras)
    mono = choose_camera(seq, opts.camera)
    frames = _frames(seq, opts.frames, mono)
    predictor = _load_predictor(opts)
    n = predictor.n if predictor else 128
    lights = _lights(opts, seq, mono, frames[0])
    names = _light_names(len(lights))
    info(f"process: {len(seq.names)} cameras, {len(frames)} frames, monocular camera {mono}, "
         f"{len(lights)} light(s), canonical texture {n}x{n}")
    hulls = _recon_stage(opts, frames, lights, n)
    cnn = _cnn_stage(opts, seq, mono, frames, lights, names, predictor)
    summary = _score_stage(opts, seq, frames, hulls, cnn, lights, names, mono)
    if opts.render:
        _render_stage(opts, mono, frames, hulls, cnn, lights, names, n)
        summary["timings_s"] = opts.timings
        write_json_atomic(out / "scores.json", summary)
    info(f"process: done; results in {out}")
    return summary


def _frames(seq, requested, mono) -> list[int]:
    frames = list(seq.frames if requested is None else requested)
    missing = sorted(set(frames) - set(seq.frames))
    if missing:
        raise InputError(f"{seq.root}: no frame(s) {missing[:5]}")
    usable = [f for f in frames if seq.mask(mono, f).any()]
    if not usable:
        raise InputError(f"{seq.root}: camera {mono!r} has an empty mask in every requested frame")
    return usable


def _lights(opts, seq, mono, f0) -> np.ndarray:
    from studio.canonical.canonicalize import estimate_subject
    from studio.pipeline.lights import default_light

    if opts.lights is not None:
        return np.asarray(opts.lights, float).reshape(-1, 3)
    cam = seq.rig[mono]
    est = estimate_subject(seq.mask(mono, f0), cam, seq.rig.floor_or_default())
    return default_light(est.g, cam, seq.rig.up)[None]


def _recon_stage(opts, frames, lights, n) -> dict:
    """Hull meshes and (g, h) per frame, from ``studio recon``'s own code."""
    import json

    from studio.commands.recon import ReconConfig, run_recon
    from studio.render.render_sequence import load_hull

    t0 = time.perf_counter()
    rdir = opts.out / "recon"
    run_recon(ReconConfig(seq_dir=opts.seq_dir, out=rdir, cameras=opts.cameras, frames=frames,
                          resolution=opts.resolution, texture_size=n, lights=list(lights.ravel()),
                          force=opts.force))
    subject = json.loads((rdir / "subject.json").read_text())
    hulls = {}
    for r in subject["frames"]:
        v, f = load_hull(str(rdir / "meshes"), None, r["frame"])
        hulls[r["frame"]] = {"mesh": (v, f), "g": np.asarray(r["g"]), "h": r["h"]}
    _stage(opts, "recon", t0)
    return hulls


def _cnn_stage(opts, seq, mono, frames, lights, names, predictor) -> dict:
    from studio.pipeline.cnn_stage import predict_sequence

    if predictor is None:
        return {}
    t0 = time.perf_counter()
    res = predict_sequence(seq, mono, frames, lights, names, predictor, opts.out / "cnn",
                           floor=seq.rig.floor_or_default())
    _stage(opts, "cnn", t0)
    return res


def _score_stage(opts, seq, frames, hulls, cnn, lights, names, mono) -> dict:
    from studio.console import info
    from studio.pipeline.scores import root_errors, score_frame

    rows = []
    for f in frames:
        hull = hulls.get(f)
        truth = seq.truth.mesh(f) if seq.truth is not None else None
        row = {"frame": f, "hull_ok": hull is not None}
        row.update(score_frame(cnn.get(f), hull["mesh"] if hull else None, truth, lights, names))
        if seq.truth is not None:
            tg, th = seq.truth.g(f), seq.truth.h(f)
            if hull:
                row.update(root_errors(hull["g"], hull["h"], tg, th, "hull"))
            if f in cnn:
                row.update(root_errors(cnn[f].frame.g, cnn[f].frame.h, tg, th, "cnn"))
        if f in cnn:
            row["cnn_ms"] = round(cnn[f].ms, 2)
        rows.append(row)
    flick = _flicker(frames, hulls, cnn, lights, names)
    summary = {"sequence": str(seq.root), "camera": mono, "lights": lights.tolist(), "light_names": names,
               "frames": rows, "flicker": flick, "means": _means(rows)}
    write_json_atomic(opts.out / "scores.json", summary)
    write_text_atomic(opts.out / "scores.csv", _csv(rows))
    for key, value in summary["means"].items():
        info(f"  mean {key}: {value:.4f}")
    return summary


def _flicker(frames, hulls, cnn, lights, names) -> dict:
    """Mean flicker of the CNN and of the hull (both on the CNN's planes) per light, and the excess."""
    from recon.shadow import canonical_shadow
    from temporal.flicker import excess_flicker, flicker

    both = [f for f in frames if f in cnn and f in hulls]
    if len(both) < 2:
        return {}
    res = {}
    for k, name in enumerate(names):
        pred = np.stack([cnn[f].shadows[k] >= 0.5 for f in both])
        ref = np.stack([canonical_shadow(*hulls[f]["mesh"], cnn[f].frame, lights[k]) for f in both])
        res[name] = {"cnn": float(flicker(pred).mean()), "hull": float(flicker(ref).mean()),
                     "excess": float(excess_flicker(pred, ref).mean())}
    return res


def _means(rows) -> dict:
    keys = sorted({k for r in rows for k, v in r.items() if isinstance(v, float)})
    return {k: float(np.mean([r[k] for r in rows if k in r])) for k in keys}


def _csv(rows) -> str:
    keys = list(dict.fromkeys(k for r in rows for k in r))
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=keys)
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def _render_stage(opts, mono, frames, hulls, cnn, lights, names, n) -> None:
    from studio.render.lights import LightSpec
    from studio.render.presets import quality
    from studio.render.render_sequence import RenderJob, run_job

    t0 = time.perf_counter()
    ok = [f for f in frames if f in hulls and (not cnn or f in cnn)]
    variants = ["none", "hull"] + (["canonical"] if cnn else [])
    specs = [LightSpec(position=tuple(float(x) for x in L), name=nm) for L, nm in zip(lights, names)]
    job = RenderJob(seq_dir=opts.seq_dir, out=opts.out / "render", lights=specs, calib=opts.cameras,
                    quality=quality(opts.preset, opts.width, opts.samples, None), camera=mono,
                    canonical=str(opts.out / "cnn") if cnn else None, hull=str(opts.out / "recon" / "meshes"),
                    variants=variants, frames=ok, texture_size=n, force=opts.force)
    run_job(job)
    _stage(opts, "render", t0)
