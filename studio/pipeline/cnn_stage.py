"""The monocular stage of ``studio process``: one camera's masks -> CNN canonical shadows per light.

Writes ``DIR/<light name>/000000.png`` (soft occupancy, 255 = occluder) and ``DIR/frames.json``
(each frame's g, h and pad: the canonical plane the textures live on), the layout that
``studio render sequence --canonical DIR`` reads.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from calib.fileio import write_image_atomic, write_json_atomic
from calib.virtual import CanonicalFrame


@dataclass(eq=False)
class CnnFrame:
    """Attributes:
        frame: the canonical frame from this camera's g and h.
        shadows: (K, N, N) float in [0, 1], one per light.
        ms: milliseconds for canonicalisation + inference.
    """

    frame: CanonicalFrame
    shadows: np.ndarray
    ms: float


def predict_sequence(seq, camera_name: str, frames, lights, names, predictor, out: Path,
                     floor=None) -> dict[int, CnnFrame]:
    """Predict every frame in ``frames`` for ``lights`` (K, 3) world; write textures under ``out``."""
    from studio.console import progress

    camera = seq.rig[camera_name]
    results: dict[int, CnnFrame] = {}
    for f in progress(frames, total=len(frames), description=f"CNN shadows ({camera_name})"):
        t = time.perf_counter()
        pred = predictor.predict(seq.mask(camera_name, f), camera, lights, floor=floor)
        results[f] = CnnFrame(pred.frame, pred.shadows, 1e3 * (time.perf_counter() - t))
        for name, shadow in zip(names, pred.shadows):
            write_image_atomic(out / name / f"{f:06d}.png", np.round(shadow * 255).astype(np.uint8))
    write_json_atomic(out / "frames.json", {
        "camera": camera_name, "checkpoint": str(predictor.path), "pad": predictor.pad,
        "frames": [{"frame": f, "g": [float(x) for x in r.frame.g], "h": float(r.frame.h),
                    "ms": round(r.ms, 2)} for f, r in results.items()]})
    return results
