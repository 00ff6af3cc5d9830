"""Mask and soft-map metrics: RMSE, IoU, Dice, root errors (pure numpy; the one copy of each).

Conventions:
- A *prediction* is a soft map in [0, 1] (or a bool mask); a *reference* is a bool mask
  (nonzero = occupied). Both have the same shape ``(..., H, W)``; leading axes are a
  batch, and every function returns one value per batch item (a float for a single map).
- IoU and Dice threshold the prediction first (``pred >= threshold``). The paper's
  "95% / 99%" variants are thresholds 0.95 and 0.99.
- Empty masks: when both masks are empty (within ``where``, if given) IoU and Dice are
  undefined and are NaN. A metric over nothing is not a perfect score: JSON writers
  write it as null, and means skip it (``np.nanmean``, :func:`summarize`,
  :func:`binned_mean`).
- ``axes``: the axes one value is taken over, by default the last two (H, W); ``None``
  takes all of them, e.g. for (nx, ny, nz) voxel occupancies.
- Root errors (:func:`root_errors`): the g error is the distance between the estimated
  and the true floor contact points measured in the floor plane (the component of
  g - g_true orthogonal to the floor's up), in cm, key ``g_err_cm``; the h error is
  100 |h - h_true| / h_true, in %, key ``h_err_pct``.
"""

from __future__ import annotations

import numpy as np

PAPER_THRESHOLDS = (0.5, 0.95, 0.99)


def _pair(pred, ref, axes=(-2, -1)):
    p = np.asarray(pred)
    r = np.asarray(ref)
    if p.shape != r.shape:
        raise ValueError(f"prediction shape {p.shape} differs from reference shape {r.shape}")
    if axes is not None and p.ndim < len(axes):
        raise ValueError(f"masks need at least {len(axes)} axes, got shape {p.shape}")
    return p, r


def _scalar(x):
    return float(x) if np.ndim(x) == 0 else x


def binarize(pred, threshold: float = 0.5) -> np.ndarray:
    """(..., H, W) soft map or bool -> bool mask ``pred >= threshold`` (bool input passes through)."""
    p = np.asarray(pred)
    return p if p.dtype == bool else p >= threshold


def rmse(pred, ref) -> float | np.ndarray:
    """(..., H, W) soft prediction in [0, 1] vs (..., H, W) reference -> root mean square error per map."""
    p, r = _pair(pred, ref)
    d = p.astype(np.float64) - (r != 0)
    return _scalar(np.sqrt(np.mean(d * d, axis=(-2, -1))))


def _counts(pred, ref, threshold, where, axes):
    p, r = _pair(pred, ref, axes)
    pb = binarize(p, threshold)
    rb = r != 0
    if where is not None:
        w = np.asarray(where, bool)
        pb, rb = pb & w, rb & w
    inter = np.sum(pb & rb, axis=axes, dtype=np.int64)
    sp = np.sum(pb, axis=axes, dtype=np.int64)
    sr = np.sum(rb, axis=axes, dtype=np.int64)
    return inter, sp, sr


def iou(pred, ref, threshold: float = 0.5, where=None, axes=(-2, -1)) -> float | np.ndarray:
    """Intersection over union of ``pred >= threshold`` and ``ref``, one value per map.

    ``pred``, ``ref``: (..., H, W) (any shape with ``axes``); ``where``: a bool mask
    broadcastable to them, the only pixels counted. NaN where both are empty.
    """
    inter, sp, sr = _counts(pred, ref, threshold, where, axes)
    union = sp + sr - inter
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(union > 0, inter / np.maximum(union, 1), np.nan)
    return _scalar(out)


def dice(pred, ref, threshold: float = 0.5, where=None, axes=(-2, -1)) -> float | np.ndarray:
    """Dice coefficient 2|P∩R| / (|P| + |R|) of ``pred >= threshold`` and ``ref``, one value per map.

    Arguments as for :func:`iou`; NaN where both are empty.
    """
    inter, sp, sr = _counts(pred, ref, threshold, where, axes)
    total = sp + sr
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(total > 0, 2 * inter / np.maximum(total, 1), np.nan)
    return _scalar(out)


def root_errors(g, h, g_true, h_true, up=(0.0, 0.0, 1.0)) -> dict[str, float | np.ndarray]:
    """``{"g_err_cm", "h_err_pct"}`` of an estimated root against the truth (module docstring).

    ``g``, ``g_true``: (..., 3) world floor contact points (metres); ``h``, ``h_true``: (...)
    metres; ``up``: (3,) world, the floor's normal. One value per leading index.
    """
    n = np.asarray(up, float)
    n = n / np.linalg.norm(n)
    d = np.asarray(g, float) - np.asarray(g_true, float)
    along = d @ n
    g_err = 100 * np.linalg.norm(d - along[..., None] * n, axis=-1)
    h_true = np.asarray(h_true, float)
    h_err = 100 * np.abs(np.asarray(h, float) - h_true) / h_true
    return {"g_err_cm": _scalar(g_err), "h_err_pct": _scalar(h_err)}


THIN_OPENING = 5  # texels: the disc whose opening removes the thin parts (limbs, a neck, gaps between legs)
THIN_MARGIN = 2   # texels the thin parts are grown by, so that a prediction's near-misses count there


def thin_region(ref, size: int = THIN_OPENING, margin: int = THIN_MARGIN) -> np.ndarray:
    """(..., H, W) bool: where the reference's thin parts are: the pixels that an opening by a
    ``size`` x ``size`` disc removes from it, grown by ``margin`` pixels into the background (not into
    the thick parts, which the overall IoU already scores)."""
    import cv2

    r = np.asarray(ref, bool)
    flat = r.reshape(-1, *r.shape[-2:]).astype(np.uint8)
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size))
    grow = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * margin + 1, 2 * margin + 1))
    out = []
    for m in flat:
        thick = cv2.morphologyEx(m, cv2.MORPH_OPEN, disc)
        out.append(cv2.dilate(m & (1 - thick), grow) & (1 - thick))
    return np.stack(out).astype(bool).reshape(r.shape)


def thin_iou(pred, ref, threshold: float = 0.5) -> float | np.ndarray:
    """IoU within the reference's thin parts (:func:`thin_region`): the limb-level score. NaN where the
    reference has no thin part, or neither mask has a pixel there."""
    region = thin_region(ref)
    return iou(pred, ref, threshold, where=region)


def mask_scores(pred, ref, thresholds=PAPER_THRESHOLDS) -> dict[str, float | np.ndarray]:
    """All canonical-space scores at once: ``{"rmse", "iou@0.5", "dice@0.5", "iou@0.95", ..., "iou_thin@0.5"}``."""
    out = {"rmse": rmse(pred, ref)}
    for t in thresholds:
        out[f"iou@{t:g}"] = iou(pred, ref, t)
        out[f"dice@{t:g}"] = dice(pred, ref, t)
    out["iou_thin@0.5"] = thin_iou(pred, ref)
    return out


def defined_mean(values) -> float:
    """The mean of the defined (finite) values of ``values`` (any shape); NaN when none is.

    The mean of per-map IoUs or Dices: undefined scores (two empty masks) are skipped.
    """
    v = np.asarray(values, np.float64)
    v = v[np.isfinite(v)]
    return float(v.mean()) if v.size else float("nan")


def summarize(values) -> dict[str, float]:
    """(K,) per-item values -> ``{"mean", "std", "median", "n"}`` (NaNs ignored)."""
    v = np.asarray(values, np.float64).ravel()
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {"mean": float("nan"), "std": float("nan"), "median": float("nan"), "n": 0}
    return {"mean": float(v.mean()), "std": float(v.std()), "median": float(np.median(v)), "n": int(v.size)}


def binned_mean(values, keys, edges) -> dict[str, np.ndarray]:
    """Mean and std of ``values`` (K,) per bin of ``keys`` (K,) with bin ``edges`` (B+1,).

    Returns ``{"edges", "mean", "std", "count"}``; empty bins get NaN.
    """
    v = np.asarray(values, np.float64).ravel()
    k = np.asarray(keys, np.float64).ravel()
    edges = np.asarray(edges, np.float64)
    idx = np.clip(np.digitize(k, edges) - 1, 0, len(edges) - 2)
    nb = len(edges) - 1
    mean = np.full(nb, np.nan)
    std = np.full(nb, np.nan)
    count = np.zeros(nb, np.int64)
    for b in range(nb):
        sel = v[(idx == b) & np.isfinite(v)]
        count[b] = sel.size
        if sel.size:
            mean[b], std[b] = sel.mean(), sel.std()
    return {"edges": edges, "mean": mean, "std": std, "count": count}
