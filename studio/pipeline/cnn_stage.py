"""The CNN stage: the monocular camera's masks -> canonical shadows per light, in memory.

:func:`cnn_frame` predicts one frame with the CNN, and with baselines (a) and (b) on the learned
root's canonical frame (:mod:`studio.canonical.root_net`: it raised baseline (b) from IoU 0.524 to
0.576 on a learned-root draw of the test split; the CNN keeps the root its weights were trained on). :func:`run_cnn_stage`
maps it over the scene's frames and writes the outputs::

    <light>/000000.png   # soft occupancy, 255 = occluder, on the frame's canonical plane for that light
    frames.json          # per frame the canonical frame (CanonicalFrame.to_dict, calibration frame and
                         # unit) and, per light, its plane (eye, normal); the internal-world frame too

With a :class:`studio.pipeline.resume.FrameCache`, a frame whose inputs (:func:`frame_digest`:
the monocular mask and camera, the lights, the weights and the root net's, the code) are an earlier record's is
not predicted again.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from calib.fileio import write_image_atomic, write_json_atomic
from calib.virtual import CanonicalFrame
from studio.canonical.baseline_inflate import inflated_shadow
from studio.canonical.baseline_planar import planar_shadow
from studio.canonical.canonicalize import canonical_mask
from studio.canonical.root_net import WEIGHTS as ROOT_WEIGHTS
from studio.canonical.root_net import learned_frame
from studio.console import progress, warn
from studio.pipeline.parallel import per_process
from studio.pipeline.pool import FramePool
from studio.pipeline.resume import STAGE_CODE, Digest, FrameCache, code_digest, digest_of_file
from studio.pipeline.scene import Scene


BASELINES = ("baseline_a", "baseline_b")


@dataclass(eq=False)
class Prediction:
    """One method's canonical shadows of one frame, internal world.

    Attributes:
        canonical: the canonical frame the shadows live on.
        shadows: (K, N, N) float in [0, 1], one per scene light, on ``canonical``'s plane for it.
        ms: milliseconds this method took for the frame.
        fallback: for the CNN, None where the shadows are its own, else why they are baseline (b)'s
            (an unusual mask shape, :class:`studio.canonical.predict.ShadowPredictor`'s ``fallback``).
    """

    canonical: CanonicalFrame
    shadows: np.ndarray
    ms: float
    fallback: str | None = None

    def textures(self) -> np.ndarray:
        """(K, N, N) uint8, 255 = occluder: the shadows as written (and as the render uses them)."""
        return np.round(self.shadows * 255).astype(np.uint8)


def cnn_frame(scene: Scene, predictor, f: int, canonical: CanonicalFrame | None = None,
              baselines: bool = True) -> dict[str, Prediction]:
    """Frame ``f`` from the monocular camera alone: method -> :class:`Prediction` for the CNN and, with
    ``baselines``, baselines (a) (planar) and (b) (inflated). The CNN's canonical frame is the camera's
    own g and h by its weights' root definition, or ``canonical`` when given (e.g. a smoothed root
    track). The baselines' is ``canonical`` too when given, else the learned root's
    (:func:`studio.canonical.root_net.learned_frame`); their times include finding it."""
    t = time.perf_counter()
    camera = scene.seq.rig[scene.mono]
    mask = scene.seq.mask(scene.mono, f)
    source = f"{scene.mono} frame {f}"
    pred = predictor.predict(mask, camera, scene.light_positions, floor=scene.floor, up=scene.up,
                             source=source, frame=canonical)
    out = {"cnn": Prediction(pred.frame, pred.shadows, 1e3 * (time.perf_counter() - t), pred.fallback)}
    if not baselines:
        return out
    t = time.perf_counter()
    frame = canonical or learned_frame(mask, camera, pred.frame, predictor.root, scene.floor, source)
    canon = pred.canonical_mask if frame is pred.frame else canonical_mask(mask, camera, frame)
    setup = time.perf_counter() - t  # the baselines' frame: each method's time includes it
    t = time.perf_counter()
    a = np.array([planar_shadow(mask, camera, frame, L) for L in scene.light_positions])
    out["baseline_a"] = Prediction(frame, a, 1e3 * (time.perf_counter() - t + setup))
    t = time.perf_counter()
    b = np.array([inflated_shadow(canon, camera.center, frame, L) for L in scene.light_positions])
    out["baseline_b"] = Prediction(frame, b, 1e3 * (time.perf_counter() - t + setup))
    return out



def run_cnn_stage(scene: Scene, predictor, out: Path | None = None, cache: FrameCache | None = None,
                  pool: FramePool | None = None) -> dict[int, dict[str, Prediction]]:
    """Every frame of the scene: frame -> method -> Prediction (:func:`cnn_frame`); writes ``out``
    (module docstring, the CNN's textures) when given; reuses ``cache``'s matching records. On a
    ``pool`` with a cluster the frames run there, each worker loading the weights once."""
    results: dict[int, dict[str, Prediction]] = {}
    cached = cache is not None and out is not None
    digests = {f: frame_digest(scene, predictor, f) for f in scene.frames} if cached else {}
    for f in scene.frames:
        got = cache.get(f, digests[f]) if cached else None
        if got is not None:
            results[f] = got
    todo = [f for f in scene.frames if f not in results]
    pool = pool or FramePool(1)
    source = predictor if pool.client is None else (str(predictor.path), predictor.flip, predictor.fallback)  # a worker loads them
    done = pool.map(_predict_frame, todo, (scene, source, out), forks=False)
    for f, (preds, files) in progress(done, total=len(todo), description=f"CNN shadows ({scene.mono})"):
        results[f] = preds
        if cached:
            cache.put(f, digests[f], preds, files)
    results = {f: results[f] for f in scene.frames}
    fell_back = [f for f, r in results.items() if r["cnn"].fallback is not None]
    if fell_back:
        warn(f"CNN: {len(fell_back)} of {len(results)} frames have a mask shape unlike the training masks "
             f"(first: frame {fell_back[0]}); they got baseline (b)'s shadows (--fallback none keeps the CNN's)")
    if out is not None:
        write_frames_json(scene, out, {f: r["cnn"] for f, r in results.items()}, predictor)
    return results


def _predict_frame(f: int, scene: Scene, predictor, out: Path | None) -> tuple[dict[str, Prediction], list[Path]]:
    """Frame ``f``'s predictions (:func:`cnn_frame`) and the CNN textures written to ``out``.
    ``predictor``: a loaded predictor, or (checkpoint path, flip, fallback) to load once per process."""
    if isinstance(predictor, tuple):
        from studio.canonical.predict import ShadowPredictor

        path, flip, fallback = predictor
        predictor = per_process("cnn", predictor, lambda: ShadowPredictor(path, flip=flip, fallback=fallback))
    preds = cnn_frame(scene, predictor, f)
    return preds, (write_textures(scene, out, f, preds["cnn"]) if out is not None else [])


def frame_digest(scene: Scene, predictor, f: int) -> str:
    """The digest of everything frame ``f``'s predictions depend on (:mod:`studio.pipeline.resume`)."""
    return Digest().add(code_digest(*STAGE_CODE["cnn"]), digest_of_file(predictor.path), predictor.pad, predictor.flip,
                        predictor.fallback,
                        digest_of_file(ROOT_WEIGHTS), scene.seq.rig[scene.mono], scene.seq.mask(scene.mono, f), scene.floor, scene.up,
                        scene.light_names, scene.light_positions).hex()


def write_textures(scene: Scene, out: Path, f: int, pred: Prediction) -> list[Path]:
    """``out/<light>/000000.png``: one prediction's textures (255 = occluder); returns the paths."""
    paths = [out / name / f"{f:06d}.png" for name in scene.light_names]
    for path, tex in zip(paths, pred.textures()):
        write_image_atomic(path, tex, force=True)
    return paths


def write_frames_json(scene: Scene, out: Path, preds: dict[int, Prediction], predictor=None) -> None:
    """frames.json: each frame's canonical frame and per-light planes, in the user's frame and internally."""
    back = scene.to_world.inverse()
    user_lights = back.points(scene.light_positions).reshape(-1, 3)

    def entry(f: int, r: Prediction) -> dict:
        c = r.canonical
        user = c.mapped(back)
        return {"frame": f, "ms": round(r.ms, 2), "fallback": r.fallback, "canonical": user.to_dict(),
                "canonical_internal": c.to_dict(), "planes": {n: user.to_dict(L) for n, L in zip(scene.light_names, user_lights)}}

    meta = {} if predictor is None else {"checkpoint": str(predictor.path), "pad": predictor.pad, "n": predictor.n}
    write_json_atomic(out / "frames.json", {
        "camera": scene.mono, **meta, "units": scene.units, "world_from_user": scene.to_world.to_dict(),
        "lights": scene.light_names, "frames": [entry(f, r) for f, r in preds.items()]}, force=True)
