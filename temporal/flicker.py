"""Flicker of a sequence of masks (DESIGN.md, Metrics): 1 - IoU between consecutive frames,
and the temporal error of issue 12 (the change the reference does not explain)."""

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


def temporal_error(pred, ref) -> np.ndarray:
    """(T, H, W) bool predicted and reference masks -> (T - 1,) float, t = 1..T-1:

    ``|(P_t xor P_{t-1}) xor (R_t xor R_{t-1})| / |P_t or R_t|``, the part of the
    prediction's frame-to-frame change that the reference's change does not explain
    (issue 12). 0 where both change alike; NaN where ``P_t or R_t`` is empty. Both
    sequences must be on common planes (the same plane per t for P and R).
    """
    p, r = np.asarray(pred, bool), np.asarray(ref, bool)
    if p.ndim != 3 or p.shape != r.shape:
        raise ValueError(f"temporal_error needs two (T, H, W) masks of one shape, got {p.shape} and {r.shape}")
    odd = ((p[1:] ^ p[:-1]) ^ (r[1:] ^ r[:-1])).sum(axis=(1, 2))
    union = (p[1:] | r[1:]).sum(axis=(1, 2))
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(union > 0, odd / np.maximum(union, 1), np.nan)
