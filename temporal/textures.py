"""Temporal smoothing of canonical textures (issue 12, part 1; docs/design.md, canonical planes).

A canonical texture is (N, N) float in [0, 1] (1 = occluder), the image of the canonical
shadow camera ``CanonicalFrame.camera(light)``. Consecutive frames have different frames
(g, h), but both cameras sit at the light L, so they differ by a rotation and intrinsics
only, and frame a's texture maps onto frame b's plane exactly by the homography
``H = K_b R_b R_a^T K_a^-1`` (:func:`plane_homography`, :func:`warp_to`). Every smoother
first warps the neighbours of frame t onto frame t's plane by it:

- :func:`ema`: exponential moving average, causal, or forward-backward for offline use;
- :func:`median`: windowed temporal median;
- :func:`flow`: motion-aware: dense optical flow (OpenCV DIS, or Farneback) from frame t to
  each warped neighbour, the neighbour warped along it onto frame t, then a weighted mean
  (Gaussian in time, down-weighted where the aligned neighbour still differs from frame t).

:data:`SMOOTHERS` names them (``none`` = no smoothing); :func:`parse_temporal` reads
``NAME[:param=value,...]`` (the ``--temporal`` option) and :func:`smooth` applies one.
Each smoother takes ``textures`` (T, N, N) float in [0, 1], canonical textures;
``frames``: T :class:`calib.virtual.CanonicalFrame`; ``light`` (3,) float, world; and
returns (T, N, N) float32 in [0, 1], each frame on its own frame's plane.
Pixels follow calib/camera.py: pixel (0, 0) is the centre of the top-left pixel, as in
``cv2.warpPerspective`` and ``cv2.remap`` (tests/temporal/test_textures.py checks it).
"""

from __future__ import annotations

import inspect

import cv2
import numpy as np

from calib.errors import InputError
from calib.virtual import CanonicalFrame


def plane_homography(frame_a: CanonicalFrame, frame_b: CanonicalFrame, light) -> np.ndarray:
    """(3, 3) float: maps pixels of frame a's canonical texture to frame b's, for ``light`` (3,) world.

    Both canonical shadow cameras are centred at the light: ``H = K_b R_b R_a^T K_a^-1``.
    """
    a, b = frame_a.camera(light), frame_b.camera(light)
    H = b.K @ b.R @ a.R.T @ np.linalg.inv(a.K)
    return H / H[2, 2]


def warp_to(texture, frame_a: CanonicalFrame, frame_b: CanonicalFrame, light,
            outside: float = 0.0) -> np.ndarray:
    """(Na, Na) float texture on frame a's plane -> (Nb, Nb) float32 on frame b's plane (bilinear).

    ``light`` (3,) world. Texels of b that see no texel of a get ``outside`` (0 = no
    occluder; NaN marks them as unknown, which the smoothers use).
    """
    H = plane_homography(frame_a, frame_b, light)
    src = np.asarray(texture, np.float32)
    return cv2.warpPerspective(src, H, (frame_b.n, frame_b.n), flags=cv2.INTER_LINEAR,
                               borderMode=cv2.BORDER_CONSTANT, borderValue=float(outside))


def _check(textures, frames) -> np.ndarray:
    x = np.asarray(textures, np.float32)
    if x.ndim != 3 or x.shape[1] != x.shape[2]:
        raise InputError(f"temporal smoothing: needs (T, N, N) textures, got shape {x.shape}")
    if len(frames) != len(x):
        raise InputError(f"temporal smoothing: {len(x)} textures but {len(frames)} canonical frames")
    return x


def _neighbours(x, frames, light, t: int, half: int) -> tuple[np.ndarray, np.ndarray]:
    """Frames t - half .. t + half (clipped) warped onto frame t's plane: (K, N, N) float32 with
    NaN where a neighbour has no texel, and (K,) int offsets s - t."""
    idx = np.arange(max(0, t - half), min(len(x), t + half + 1))
    out = np.stack([x[t] if s == t else warp_to(x[s], frames[s], frames[t], light, np.nan)
                    for s in idx])
    return out, idx - t


def none(textures, frames, light) -> np.ndarray:
    """No smoothing: the textures as (T, N, N) float32."""
    return _check(textures, frames).copy()


def ema(textures, frames, light, alpha: float = 0.5, offline: bool = False) -> np.ndarray:
    """Exponential moving average on frame t's plane: ``s_t = alpha x_t + (1 - alpha) warp(s_{t-1})``.

    ``alpha`` in (0, 1]: the new frame's weight. ``offline``: also run it backward in time
    and average both passes (no net lag on steady motion, at the price of blur).
    """
    x = _check(textures, frames)
    if not 0 < alpha <= 1:
        raise InputError(f"temporal ema: alpha must be in (0, 1], got {alpha}")

    def run(order):
        out = np.empty_like(x)
        prev = None
        for i, t in enumerate(order):
            if i:
                w = warp_to(out[prev], frames[prev], frames[t], light, np.nan)
                out[t] = np.where(np.isnan(w), x[t], alpha * x[t] + (1 - alpha) * np.nan_to_num(w))
            else:
                out[t] = x[t]
            prev = t
        return out

    fwd = run(range(len(x)))
    return 0.5 * (fwd + run(range(len(x) - 1, -1, -1))) if offline else fwd


def median(textures, frames, light, window: int = 5) -> np.ndarray:
    """Temporal median over ``window`` frames centred on t (clipped at the ends), warped onto t's plane."""
    x = _check(textures, frames)
    if window < 1:
        raise InputError(f"temporal median: window must be >= 1, got {window}")
    return np.stack([np.nanmedian(_neighbours(x, frames, light, t, window // 2)[0], axis=0)
                     for t in range(len(x))]).astype(np.float32)


FLOW_METHODS = ("dis", "farneback")


def _dense_flow(ref, mov, method: str, blur: float, smooth: float = 0.0) -> np.ndarray:
    """(N, N) float ref and mov (NaN = unknown, read as 0) -> (N, N, 2) float32 flow f in pixels
    with ``ref(x) ~ mov(x + f(x))``; both are blurred by a Gaussian of ``blur`` px first, and the
    flow itself by one of ``smooth`` px after (0: not), so that it follows the body's motion and
    not each frame's outline noise."""
    def u8(a):
        a = np.nan_to_num(a, nan=0.0).astype(np.float32)
        if blur > 0:
            a = cv2.GaussianBlur(a, (0, 0), blur)
        return np.clip(a * 255 + 0.5, 0, 255).astype(np.uint8)
    a, b = u8(ref), u8(mov)
    if method == "dis":
        f = cv2.DISOpticalFlow_create(cv2.DISOPTICAL_FLOW_PRESET_MEDIUM).calc(a, b, None)
    else:
        f = cv2.calcOpticalFlowFarneback(a, b, None, 0.5, 3, 9, 3, 5, 1.1, 0)
    return cv2.GaussianBlur(f, (0, 0), smooth) if smooth > 0 else f


def _follow(mov, f) -> np.ndarray:
    """(N, N) float32 mov (NaN = unknown), (N, N, 2) flow -> mov(x + f(x)), NaN outside."""
    n_y, n_x = mov.shape
    gx, gy = np.meshgrid(np.arange(n_x, dtype=np.float32), np.arange(n_y, dtype=np.float32))
    return cv2.remap(mov, gx + f[..., 0], gy + f[..., 1], cv2.INTER_LINEAR,
                     borderMode=cv2.BORDER_CONSTANT, borderValue=np.nan)


def flow(textures, frames, light, window: int = 5, sigma: float = 1.5, residual: float = 0.25,
         blur: float = 1.5, method: str = "dis", smooth: float = 0.0) -> np.ndarray:
    """Motion-aware average: neighbours warped onto frame t by the plane homography, then by
    dense optical flow (``method`` ``dis`` or ``farneback``) from frame t to each, then averaged.

    ``window``: frames centred on t (clipped at the ends); ``sigma``: the Gaussian time weight's
    width in frames; ``residual``: a neighbour's pixel weight is ``1 / (1 + (r / residual)^2)``
    with r the |aligned - frame t| difference blurred by ``blur`` px (so pixel noise averages
    out and misalignment does not); ``blur``: also the pre-blur (px) of the flow's inputs;
    ``smooth``: the flow field's own Gaussian blur (px), so that it follows the body's motion
    rather than aligning each neighbour's outline noise onto frame t's.
    """
    x = _check(textures, frames)
    if window < 1 or sigma <= 0 or residual <= 0 or blur < 0 or smooth < 0:
        raise InputError("temporal flow: needs window >= 1, sigma > 0, residual > 0, blur >= 0, smooth >= 0 "
                         f"(got {window}, {sigma}, {residual}, {blur}, {smooth})")
    if method not in FLOW_METHODS:
        raise InputError(f"temporal flow: unknown method {method!r} (known: {', '.join(FLOW_METHODS)})")
    out = np.empty_like(x)
    for t in range(len(x)):
        warped, dt = _neighbours(x, frames, light, t, window // 2)
        num, den = x[t].copy(), np.ones_like(x[t])
        for w, d in zip(warped, dt):
            if d == 0:
                continue
            al = _follow(w, _dense_flow(x[t], w, method, blur, smooth))
            ok = np.isfinite(al)
            diff = np.where(ok, np.abs(np.nan_to_num(al) - x[t]), 0).astype(np.float32)
            r = cv2.GaussianBlur(diff, (0, 0), blur) if blur > 0 else diff
            wt = np.exp(-0.5 * (d / sigma) ** 2) / (1 + (r / residual) ** 2) * ok
            num += wt * np.nan_to_num(al)
            den += wt
        out[t] = num / den
    return out


SMOOTHERS = {"none": none, "ema": ema, "median": median, "flow": flow}


def _value(text: str, default, where: str):
    try:
        if isinstance(default, bool):
            v = {"true": True, "1": True, "yes": True, "false": False, "0": False, "no": False}
            return v[text.strip().lower()]
        return type(default)(text.strip())
    except (KeyError, ValueError):
        raise InputError(f"{where}: {text!r} is not a {type(default).__name__}") from None


def parse_temporal(spec: str) -> tuple[str, dict]:
    """``NAME[:param=value,...]`` (e.g. ``flow:window=5,sigma=1.5``) -> (name, params).

    Values take the type of the parameter's default. One-line InputError for an unknown
    name or parameter, or a value that does not parse; ``none`` takes no parameters.
    """
    name, _, rest = str(spec).strip().partition(":")
    name = name.strip().lower()
    if name not in SMOOTHERS:
        raise InputError(f"--temporal {spec!r}: unknown method {name!r} (known: {', '.join(SMOOTHERS)})")
    defaults = {p.name: p.default for p in inspect.signature(SMOOTHERS[name]).parameters.values()
                if p.default is not inspect.Parameter.empty}
    params = {}
    for item in filter(None, (s.strip() for s in rest.split(","))):
        key, eq, text = item.partition("=")
        key = key.strip()
        if not eq or key not in defaults:
            known = ", ".join(defaults) or "none"
            raise InputError(f"--temporal {spec!r}: {name} has no parameter {item!r} (known: {known})")
        params[key] = _value(text, defaults[key], f"--temporal {spec!r}: {key}")
    return name, params


def smooth(textures, frames, light, spec: str = "none") -> np.ndarray:
    """Apply the smoother ``spec`` (see :func:`parse_temporal`) to (T, N, N) float textures -> (T, N, N) float32."""
    name, params = parse_temporal(spec)
    return SMOOTHERS[name](textures, frames, light, **params)
