"""The colour rule for a prediction drawn over its reference (the one copy; used by the videos and the grids).

White: both occupied. Red: the reference only (missed). Cyan: the prediction only
(spurious). Black: neither. Masks are thresholded at 0.5 (``>=``), as in reports.metrics.
"""

from __future__ import annotations

import numpy as np

OVERLAY_COLOURS = {"both": (255, 255, 255), "missed": (255, 0, 0), "spurious": (0, 255, 255),
                   "neither": (0, 0, 0)}
OVERLAY_LEGEND = "white both, red missed, cyan spurious"


def error_overlay(pred, ref, threshold: float = 0.5) -> np.ndarray:
    """(..., H, W) prediction and reference -> (..., H, W, 3) uint8 RGB by :data:`OVERLAY_COLOURS`.

    ``pred`` and ``ref`` are soft maps in [0, 1] or bool masks of the same shape; each is
    occupied where ``>= threshold``.
    """
    p, r = np.asarray(pred), np.asarray(ref)
    if p.shape != r.shape:
        raise ValueError(f"prediction shape {p.shape} differs from reference shape {r.shape}")
    p, r = p >= threshold, r >= threshold
    img = np.zeros(p.shape + (3,), np.uint8)
    img[p & r] = OVERLAY_COLOURS["both"]
    img[r & ~p] = OVERLAY_COLOURS["missed"]
    img[p & ~r] = OVERLAY_COLOURS["spurious"]
    return img
