"""Flicker of a sequence of masks (DESIGN.md, Metrics): 1 - IoU between consecutive frames."""

from __future__ import annotations

import numpy as np

from reports.metrics import iou


def flicker(masks) -> np.ndarray:
    """(T, H, W) bool masks -> (T - 1,) float: 1 - IoU(P_t, P_{t-1}) for t = 1..T-1.

    Two empty consecutive masks have no IoU (:mod:`reports.metrics`), so their flicker is NaN.
    """
    m = np.asarray(masks, bool)
    if m.ndim != 3:
        raise ValueError(f"flicker needs (T, H, W) masks, got shape {m.shape}")
    return 1.0 - np.asarray(iou(m[1:], m[:-1]), float).reshape(-1)


def excess_flicker(pred, ref) -> np.ndarray:
    """(T, H, W) predicted and reference masks -> (T - 1,) |flicker(pred) - flicker(ref)|.

    The reference's own flicker is the true motion; only the excess is the method's.
    """
    return np.abs(flicker(pred) - flicker(ref))
