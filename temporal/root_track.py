"""A smooth track of the subject's root (g, h) over an offline sequence (issue 12, part 1).

g from one camera jumps by 10-30 cm when the lowest mask pixel switches feet, and a frame
may be missing (NaN) or an outlier. The sequence is offline, so both filters look both ways:

- :func:`robust_savgol`: a Savitzky-Golay filter (``scipy.signal.savgol_filter``).
- :func:`one_euro_fb`: the one-euro filter (Casiez et al., CHI 2012; :func:`one_euro`) run
  forward and backward and averaged, after padding both ends by an odd reflection so that
  the start-up transient falls in the padding. The forward lag and the backward lead cancel
  on constant-speed motion.

Both are made robust by :func:`robust_smooth`: missing frames interpolated, a short running
median (3 frames by default) against single-frame spikes, then iterative outlier rejection
(frames whose residual exceeds ``k`` robust sigmas are dropped, re-filled by interpolation,
and the filter is run again).

Both preserve a constant-speed line (Savitzky-Golay of order >= 1 exactly; the one-euro pair
to well under a millimetre once the sequence is longer than a few time constants).

Frames: g is a (3,) point in the internal world (docs/design.md: Z up, floor z = 0, metres);
h is in metres. Parameters are in seconds and Hz; ``fps`` turns them into frames.
:func:`root_track` smooths g and h from one camera; :func:`body_centre_track` smooths
per-frame body-centre floor points (e.g. the floor point below the silhouette's centre of
mass, computed by the caller), which follow the body rather than the feet.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import median_filter
from scipy.signal import savgol_filter

from calib.errors import InputError

METHODS = ("savgol", "one_euro")


def fill_missing(x) -> np.ndarray:
    """(F, D) or (F,) float with NaN rows -> the same shape, NaN rows linearly interpolated in time.

    A row counts as missing if any of its entries is NaN or infinite. Before the first and
    after the last valid row the nearest valid value is held. One-line InputError if none is valid.
    """
    a = np.asarray(x, float)
    a2 = a.reshape(len(a), -1)
    ok = np.all(np.isfinite(a2), axis=1)
    if not ok.any():
        raise InputError(f"root track: all {len(a)} frames are missing (NaN)")
    t = np.arange(len(a2))
    out = np.stack([np.interp(t, t[ok], a2[ok, d]) for d in range(a2.shape[1])], axis=1)
    return out.reshape(a.shape)


def window_frames(fps: float, window_s: float, order: int, n_frames: int) -> int:
    """The Savitzky-Golay window in frames: ``window_s * fps`` rounded to odd, at least
    ``order + 1``, at most ``n_frames`` (odd)."""
    if not (fps > 0 and window_s > 0):
        raise InputError(f"root track: fps ({fps}) and window_s ({window_s}) must be positive")
    w = max(int(round(window_s * fps)) | 1, (order + 1) | 1)
    top = n_frames if n_frames % 2 else n_frames - 1
    return min(w, top)


def robust_savgol(x, fps: float, window_s: float = 0.4, order: int = 1, **robust) -> np.ndarray:
    """(F, D) or (F,) float signal, NaN = missing -> the same shape, smoothed.

    ``window_s``: the Savitzky-Golay window (s, rounded to an odd number of frames);
    ``order``: its polynomial order (1 = a moving line fit: constant-speed motion passes
    exactly, and noise is averaged hardest). ``robust``: as for :func:`robust_smooth`.
    """
    def fit(a):
        w = window_frames(fps, window_s, order, len(a))
        return savgol_filter(a, w, min(order, w - 1), axis=0, mode="interp")
    return robust_smooth(fit, x, fps, **robust)


def robust_smooth(fit, x, fps: float, median_s: float = 0.1, k: float = 3.0, iters: int = 5,
                  min_sigma: float = 0.005) -> np.ndarray:
    """Outlier-robust smoothing of (F, D) or (F,) float ``x`` (NaN = missing) by ``fit``.

    ``fit``: (F, D) finite -> (F, D), a smoother. Missing frames are interpolated; a running
    median over ``median_s`` seconds (rounded to an odd number of frames, at least 3; 0 =
    off) removes single-frame spikes (a median of a monotone signal is the signal, so lines
    pass); then, up to ``iters`` times, frames whose residual norm to the fit exceeds ``k``
    robust sigmas (1.4826 x the median residual, at least ``min_sigma`` in the signal's
    units) are dropped, re-filled by interpolation, and the fit is run again.
    """
    a = np.asarray(x, float)
    x2 = a.reshape(len(a), -1)
    F = len(x2)
    ok = np.all(np.isfinite(x2), axis=1)
    base = fill_missing(x2)
    if F < 3:
        return base.reshape(a.shape)
    if median_s > 0:
        m = min(max(int(round(median_s * fps)) | 1, 3), F if F % 2 else F - 1)
        base = median_filter(base, size=(m, 1), mode="nearest")
    keep = ok
    for _ in range(max(iters, 1)):
        s = fit(fill_missing(np.where(keep[:, None], base, np.nan)))
        r = np.linalg.norm(base - s, axis=1)
        sigma = max(1.4826 * np.median(r[keep]), min_sigma)
        new = ok & (r <= k * sigma)
        if np.array_equal(new, keep) or new.sum() < 3:
            break
        keep = new
    return s.reshape(a.shape)


def _alpha(cutoff, fps: float):
    """The exponential smoothing factor of a first-order low-pass at ``cutoff`` Hz."""
    tau = 1.0 / (2 * np.pi * cutoff)
    return 1.0 / (1.0 + tau * fps)


def one_euro(x, fps: float, min_cutoff: float = 1.0, beta: float = 0.0,
             d_cutoff: float = 1.0) -> np.ndarray:
    """(F, D) or (F,) float, finite -> the same shape: the causal one-euro filter.

    The cutoff rises with the filtered speed, ``min_cutoff + beta * |dx/dt|`` (Hz; the speed
    is the norm over the D components in units per second, low-passed at ``d_cutoff`` Hz),
    so slow motion is smoothed hard and fast motion lags little. Starts at the first sample.
    """
    a = np.asarray(x, float)
    x2 = a.reshape(len(a), -1)
    out = np.empty_like(x2)
    ad = _alpha(d_cutoff, fps)
    prev, dprev = x2[0].copy(), np.zeros(x2.shape[1])
    out[0] = prev
    for t in range(1, len(x2)):
        dprev = ad * (x2[t] - prev) * fps + (1 - ad) * dprev
        a_t = _alpha(min_cutoff + beta * np.linalg.norm(dprev), fps)
        prev = a_t * x2[t] + (1 - a_t) * prev
        out[t] = prev
    return out.reshape(a.shape)


def one_euro_fb(x, fps: float, min_cutoff: float = 1.0, beta: float = 0.0,
                d_cutoff: float = 1.0, pad_s: float = 1.0, **robust) -> np.ndarray:
    """(F, D) or (F,) float, NaN = missing -> the same shape: forward-backward one-euro.

    Missing frames are interpolated (:func:`fill_missing`), both ends are padded by an odd
    reflection of ``pad_s`` seconds (at most F - 1 frames) about a line fitted to the end's
    first ``pad_s`` seconds (so the end's own noise does not bias the padding; a line continues exactly),
    the filter (:func:`one_euro`) runs forward and, on the reversed signal, backward, and
    the two are averaged. Parameters as for :func:`one_euro`; ``robust`` as for
    :func:`robust_smooth` (outlier rejection around the forward-backward fit).
    """
    def fit(x2):
        p = int(min(round(pad_s * fps), len(x2) - 1))
        if p > 0:
            a0, a1 = _end_value(x2, p), _end_value(x2[::-1], p)
            x2 = np.concatenate([2 * a0 - x2[p:0:-1], x2, 2 * a1 - x2[-2:-p - 2:-1]])
        args = (fps, min_cutoff, beta, d_cutoff)
        both = 0.5 * (one_euro(x2, *args) + one_euro(x2[::-1], *args)[::-1])
        return both[p:len(both) - p]
    return robust_smooth(fit, x, fps, **robust)


def _end_value(x2, p: int) -> np.ndarray:
    """(F, D) -> (D,): a line fitted to the first p + 1 frames, at frame 0 (the reflection's centre)."""
    t = np.arange(p + 1, dtype=float)
    coef = np.polyfit(t, x2[:p + 1], 1)
    return coef[1]


def smooth_track(x, fps: float, method: str = "savgol", **params) -> np.ndarray:
    """(F, D) or (F,) float, NaN = missing -> the same shape, by ``method`` in :data:`METHODS`.

    ``savgol``: :func:`robust_savgol`; ``one_euro``: :func:`one_euro_fb`; ``params`` go to it.
    """
    if method == "savgol":
        return robust_savgol(x, fps, **params)
    if method == "one_euro":
        return one_euro_fb(x, fps, **params)
    raise InputError(f"root track: unknown method {method!r} (known: {', '.join(METHODS)})")


def root_track(g, h, fps: float, method: str = "savgol", **params) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame floor point and height -> the smoothed (g, h).

    ``g``: (F, 3) float, internal world (Z up, floor z = 0, metres), NaN rows = missing;
    ``h``: (F,) float metres, NaN = missing. Returns g (F, 3) float, world, and h (F,)
    float, metres, every frame filled. g and h are smoothed separately by
    :func:`smooth_track` with the same ``method`` and ``params`` (``min_sigma`` is metres).
    """
    g = np.asarray(g, float).reshape(-1, 3)
    h = np.asarray(h, float).reshape(-1)
    if len(g) != len(h):
        raise InputError(f"root track: {len(g)} floor points but {len(h)} heights")
    return smooth_track(g, fps, method, **params), smooth_track(h, fps, method, **params)


def body_centre_track(centres, h, fps: float, method: str = "savgol",
                      **params) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame body-centre floor points and heights -> smoothed (g, h), as :func:`root_track`.

    ``centres``: (F, 3) float, internal world: the floor point below the body's centre
    (e.g. below the silhouette's centre of mass; the caller computes it), NaN rows = missing.
    It does not switch with the feet, so it makes a steadier root than the lowest mask pixel.
    ``h``: (F,) float metres. Returns g (F, 3) float, world, and h (F,) float, metres.
    """
    return root_track(centres, h, fps, method, **params)
