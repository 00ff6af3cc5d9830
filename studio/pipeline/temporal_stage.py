"""The temporal stage: smooth CNN shadows over the sequence (``--temporal NAME[:param=value,...]``).

Two steps, both offline (they look both ways):

1. **The root track** (``cnn_track``). g from one camera jumps when the lowest mask pixel
   switches feet, so the canonical frame jumps with it. The per-frame g and h are smoothed by
   a robust Savitzky-Golay filter over 0.3 s (:mod:`temporal.root_track`), and the CNN
   predicts again on the smoothed frames. The track follows the feet estimate the CNN was
   trained with: a track of the floor point below the silhouette's centre of mass had a lower
   g error (8.5 against 10.1 cm on a MakeHuman test body) but cost the CNN 0.03 IoU, because
   the model learned the feet estimate's frames (docs/design.md, "Temporal smoothing").
2. **The textures** (``cnn_<name>``): each ``--temporal`` smoother (:mod:`temporal.textures`:
   ``ema``, ``median``, ``flow``) runs on the tracked CNN's textures per light; neighbours are
   first warped onto each frame's plane by the planes' homography.

Outputs: ``temporal/<method>/<light>/000000.png`` and ``temporal/<method>/frames.json``.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from calib.errors import InputError
from calib.virtual import CanonicalFrame
from studio.console import info, progress
from studio.pipeline.cnn_stage import Prediction, cnn_frame, write_frames_json, write_textures
from studio.pipeline.scene import Scene
from temporal.root_track import robust_savgol
from temporal.textures import parse_temporal, smooth

TRACK_WINDOW_S = 0.3  # seconds (measured: 0.3 kept the CNN's IoU on a MakeHuman test body; 0.5 and 1.0 cost 0.01)


def method_name(spec: str) -> str:
    """``flow:window=7`` -> ``cnn_flow_window7`` (a key for scores.json and a folder name)."""
    name, params = parse_temporal(spec)
    return "_".join(["cnn", name] + [f"{k}{v}".replace(".", "p") for k, v in sorted(params.items())])


def parse_specs(specs) -> list[str]:
    """The smoother specs to run (``none`` dropped), validated; one-line InputError otherwise."""
    out = [s for s in (specs or []) if s != "none"]
    for s in out:
        parse_temporal(s)
    names = [method_name(s) for s in out]
    if len(set(names)) != len(names):
        raise InputError(f"--temporal: the same smoother is given twice ({', '.join(out)})")
    return out


def tracked_frames(scene: Scene, preds: dict[int, dict[str, Prediction]]) -> dict[int, CanonicalFrame]:
    """frame -> the canonical frame on the smoothed root track of the CNN's own g and h."""
    frames = [f for f in scene.frames if f in preds]
    raw = [preds[f]["cnn"].canonical for f in frames]
    g, h = np.array([c.g for c in raw]), np.array([c.h for c in raw])
    g_s = robust_savgol(g, scene.seq.fps, window_s=TRACK_WINDOW_S)
    h_s = robust_savgol(h, scene.seq.fps, window_s=TRACK_WINDOW_S)
    g_s[:, 2] = 0.0  # on the floor (z = 0 in the internal world)
    return {f: CanonicalFrame(g, float(hh), n=c.n, pad=c.pad, up=c.up) for f, g, hh, c in zip(frames, g_s, h_s, raw)}


def run_temporal_stage(scene: Scene, predictor, preds: dict[int, dict[str, Prediction]], specs: list[str],
                       out: Path | None = None) -> dict[int, dict[str, Prediction]]:
    """Add ``cnn_track`` and one ``cnn_<smoother>`` per spec to every frame's predictions (in place)."""
    specs = parse_specs(specs)
    if not specs or len(preds) < 2:
        return preds
    frames = [f for f in scene.frames if f in preds]
    track = tracked_frames(scene, preds)
    for f in progress(frames, total=len(frames), description="CNN on the root track"):
        preds[f]["cnn_track"] = cnn_frame(scene, predictor, f, canonical=track[f], baselines=False)["cnn"]
    for spec in specs:
        name, t0 = method_name(spec), time.perf_counter()
        planes = [preds[f]["cnn_track"].canonical for f in frames]
        per_light = [smooth(np.stack([preds[f]["cnn_track"].shadows[k] for f in frames]), planes, L, spec)
                     for k, L in enumerate(scene.light_positions)]
        ms = 1e3 * (time.perf_counter() - t0) / len(frames)
        for i, f in enumerate(frames):
            base = preds[f]["cnn_track"]
            preds[f][name] = Prediction(base.canonical, np.stack([s[i] for s in per_light]), base.ms + ms)
        info(f"temporal {spec}: {ms:.1f} ms/frame (plus the tracked CNN)")
    if out is not None:
        for name in ["cnn_track"] + [method_name(s) for s in specs]:
            for f in frames:
                write_textures(scene, out / name, f, preds[f][name])
            write_frames_json(scene, out / name, {f: preds[f][name] for f in frames})
    return preds
