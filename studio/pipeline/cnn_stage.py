"""The CNN stage: the monocular camera's masks -> CNN canonical shadows per light, in memory.

:func:`cnn_frame` predicts one frame; :func:`run_cnn_stage` maps it over the scene's frames
and writes the outputs::

    <light>/000000.png   # soft occupancy, 255 = occluder, on the frame's canonical plane for that light
    frames.json          # per frame the canonical frame (CalibFrame.to_dict, calibration frame and
                         # unit) and, per light, its plane (eye, normal); the internal-world frame too
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from calib.fileio import write_image_atomic, write_json_atomic
from calib.virtual import CanonicalFrame
from studio.console import progress
from studio.pipeline.scene import Scene


@dataclass(eq=False)
class CnnFrame:
    """One frame's CNN output, internal world.

    Attributes:
        frame: the frame index.
        canonical: the canonical frame from the monocular camera's own g and h.
        shadows: (K, N, N) float in [0, 1], one per scene light, on ``canonical``'s plane for it.
        ms: milliseconds for canonicalisation + inference.
    """

    frame: int
    canonical: CanonicalFrame
    shadows: np.ndarray
    ms: float

    def textures(self) -> np.ndarray:
        """(K, N, N) uint8, 255 = occluder: the shadows as written (and as the render uses them)."""
        return np.round(self.shadows * 255).astype(np.uint8)


def cnn_frame(scene: Scene, predictor, f: int) -> CnnFrame:
    """The CNN's canonical shadows of frame ``f`` from the monocular camera alone."""
    t = time.perf_counter()
    camera = scene.seq.rig[scene.mono]
    pred = predictor.predict(scene.seq.mask(scene.mono, f), camera, scene.light_positions, floor=scene.floor,
                             up=scene.up, source=f"{scene.mono} frame {f}")
    return CnnFrame(f, pred.frame, pred.shadows, 1e3 * (time.perf_counter() - t))


def run_cnn_stage(scene: Scene, predictor, out: Path | None = None) -> dict[int, CnnFrame]:
    """Every frame of the scene through the CNN; writes ``out`` (module docstring) when given."""
    results: dict[int, CnnFrame] = {}
    for f in progress(scene.frames, total=len(scene.frames), description=f"CNN shadows ({scene.mono})"):
        results[f] = r = cnn_frame(scene, predictor, f)
        if out is not None:
            for name, tex in zip(scene.light_names, r.textures()):
                write_image_atomic(out / name / f"{f:06d}.png", tex, force=True)
    if out is not None:
        write_json_atomic(out / "frames.json", frames_json(scene, predictor, results), force=True)
    return results


def frames_json(scene: Scene, predictor, results: dict[int, CnnFrame]) -> dict:
    """frames.json: each frame's canonical frame and per-light planes, in the user's frame and internally."""
    back = scene.to_world.inverse()
    user_lights = back.points(scene.light_positions).reshape(-1, 3)

    def entry(r: CnnFrame) -> dict:
        c = r.canonical
        user = CanonicalFrame(back.points(c.g), back.length(c.h), n=c.n, pad=c.pad, up=back.directions(c.up))
        return {"frame": r.frame, "ms": round(r.ms, 2), "canonical": user.to_dict(),
                "canonical_internal": c.to_dict(),
                "planes": {n: user.to_dict(L) for n, L in zip(scene.light_names, user_lights)}}

    return {"camera": scene.mono, "checkpoint": str(predictor.path), "pad": predictor.pad, "n": predictor.n,
            "units": scene.units, "world_from_user": scene.to_world.to_dict(), "lights": scene.light_names,
            "frames": [entry(r) for r in results.values()]}
