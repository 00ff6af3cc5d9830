"""Flicker of a sequence of masks (DESIGN.md, Metrics): 1 - IoU between consecutive frames."""

from __future__ import annotations

import numpy as np


def flicker(masks) -> np.ndarray:
    """(T, H, W) bool masks -> (T - 1,) float: 1 - IoU(P_t, P_{t-1}) for t = 1..T-1.

    Two empty consecutive masks count as identical (flicker 0).
    """
    m = np.asarray(masks, bool)
    if m.ndim != 3:
        raise ValueError(f"flicker needs (T, H, W) masks, got shape {m.shape}")
    a, b = m[1:], m[:-1]
    inter = np.logical_and(a, b).sum(axis=(1, 2))
    union = np.logical_or(a, b).sum(axis=(1, 2))
    with np.errstate(invalid="ignore", divide="ignore"):
        iou = np.where(union > 0, inter / np.maximum(union, 1), 1.0)
    return 1.0 - iou


def excess_flicker(pred, ref) -> np.ndarray:
    """(T, H, W) predicted and reference masks -> (T - 1,) |flicker(pred) - flicker(ref)|.

    The reference's own flicker is the true motion; only the excess is the method's.
    """
    return np.abs(flicker(pred) - flicker(ref))
