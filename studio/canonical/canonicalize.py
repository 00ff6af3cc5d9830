"""Canonicalisation from one camera (docs/design.md, "The canonical planes are virtual cameras").

- :func:`estimate_subject`: a mask and its camera -> floor contact point g and height h
  (feet ray with the floor; head ray with the vertical through g). The learned correction of g
  is :mod:`studio.canonical.root_net`'s.
- :func:`canonical_mask`: the mask resampled on the canonical segmentation plane
  (through the camera, distortion included).
- :func:`mask_from_canonical`: the inverse warp, canonical texture -> camera image.

Conventions for cameras and pixels: :mod:`calib.camera`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from calib.camera import Camera
from calib.errors import InputError
from calib.plane import Plane
from calib.virtual import DEFAULT_PAD, CanonicalFrame

BAND = 0.02  # fraction of the mask's vertical extent that counts as "feet" / "head"


@dataclass(frozen=True)
class SubjectEstimate:
    """g and h from one view, with the pixels they came from.

    Attributes:
        g: (3,) float, world: floor contact point.
        h: height in metres.
        feet_px: (K, 2) float, pixels of the feet band.
        head_px: (2,) float, pixel of the top of the head.
        root: how g was found: "estimated" (this module), or "learned" (:mod:`studio.canonical.root_net`)
            and why not where it was not applied.
    """

    g: np.ndarray
    h: float
    feet_px: np.ndarray
    head_px: np.ndarray
    root: str = "estimated"

    def frame(self, n: int = 128, pad: float = DEFAULT_PAD, up=(0.0, 0.0, 1.0)) -> CanonicalFrame:
        return CanonicalFrame(self.g, self.h, n=n, pad=pad, up=np.asarray(up, float))


def _mask_pixels(mask) -> np.ndarray:
    """(H, W) mask -> (K, 2) float pixels (u, v) of its boundary (all pixels if tiny)."""
    import cv2

    m = (np.asarray(mask) != 0).astype(np.uint8)
    contours, _ = cv2.findContours(m, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        return np.zeros((0, 2))
    return np.concatenate([c.reshape(-1, 2) for c in contours]).astype(float)


def image_up(camera: Camera, pixel, up) -> np.ndarray:
    """(2,) unit image direction of world ``up`` (3,) at ``pixel`` (2,) (ideal-pixel approximation)."""
    a, b, c = camera.K @ camera.R @ np.asarray(up, float)
    d = np.array([a - c * pixel[0], b - c * pixel[1]])
    norm = np.linalg.norm(d)
    return d / norm if norm > 1e-12 else np.array([0.0, -1.0])


def estimate_subject(mask, camera: Camera, floor: Plane | None = None, up=None,
                     source: str = "mask") -> SubjectEstimate:
    """(H, W) mask (subject = nonzero) seen by ``camera`` -> g and h.

    g is the mean floor point of the rays through the lowest band of the mask (the
    feet, "lowest" along the image direction of world up); h is the highest point at
    which a ray through the top band passes the vertical line through g.
    """
    floor = floor or Plane.floor()
    up = floor.normal if up is None else np.asarray(up, float) / np.linalg.norm(up)
    if np.asarray(mask).shape != (camera.height, camera.width):
        raise InputError(f"{source}: mask is {np.asarray(mask).shape[::-1]} (W, H) but camera "
                         f"{camera.name!r} is {camera.image_size}")
    px = _mask_pixels(mask)
    if len(px) < 3:
        raise InputError(f"{source}: the mask is empty")
    d = image_up(camera, px.mean(axis=0), up)
    s = px @ d
    lo, hi = s.min(), s.max()
    band = BAND * max(hi - lo, 1.0)
    feet = px[s <= lo + band]
    hits = camera.intersect_plane(feet, floor)
    hits = hits[np.all(np.isfinite(hits), axis=1)]
    if len(hits) == 0:
        raise InputError(f"{source}: the feet rays of camera {camera.name!r} miss the floor")
    g = floor.project_points(hits.mean(axis=0))[0]
    head = px[s >= hi - band]
    heights = _heights_on_vertical(camera, head, g, up)
    if not np.any(np.isfinite(heights)) or np.nanmax(heights) <= 0:
        raise InputError(f"{source}: could not find the head above the floor in camera {camera.name!r}")
    k = int(np.nanargmax(heights))
    return SubjectEstimate(g=g, h=float(heights[k]), feet_px=feet, head_px=head[k])


def height_on_vertical(camera: Camera, pixel, g, up) -> float:
    """The height above ``g`` (3,) world at which the ray through ``pixel`` (2,) passes closest to the
    vertical line ``g + t up`` (NaN if the ray is parallel to it)."""
    return float(_heights_on_vertical(camera, np.asarray(pixel, float).reshape(1, 2), g, np.asarray(up, float))[0])


def _heights_on_vertical(camera: Camera, pixels, g, up) -> np.ndarray:
    """(K, 2) pixels -> (K,) heights above g where each ray passes closest to the line g + t up."""
    d = camera.rays(pixels)
    c = camera.center
    w0 = c - g
    b = d @ up
    denom = 1.0 - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        # closest points of the lines c + s d and g + t u (|d| = |u| = 1)
        t = ((w0 @ up) - b * (d @ w0)) / denom
    t[denom < 1e-9] = np.nan
    return t


def texel_points(frame: CanonicalFrame, eye) -> np.ndarray:
    """(N*N, 3) float, world: the centre of every texel of the canonical plane facing ``eye`` (3,).

    Row-major (v, u) order; the plane passes through O and faces ``eye``.
    """
    cam = frame.camera(eye)
    n = frame.n
    u, v = np.meshgrid(np.arange(n, dtype=float), np.arange(n, dtype=float))
    px = np.stack([u.ravel(), v.ravel()], axis=1)
    depth = np.linalg.norm(frame.center - np.asarray(eye, float))
    return cam.unproject(px, depth)


def canonical_mask(mask, camera: Camera, frame: CanonicalFrame) -> np.ndarray:
    """(H, W) mask of ``camera`` -> (N, N) float32 in [0, 1]: the canonical segmentation mask.

    For every texel, its 3D point on the canonical plane facing the camera is projected
    into the camera (with distortion) and the mask is sampled bilinearly.
    """
    import cv2

    pts = texel_points(frame, camera.center)
    uv = camera.project(pts).astype(np.float32)
    n = frame.n
    mx = np.nan_to_num(uv[:, 0], nan=-1e6).reshape(n, n)
    my = np.nan_to_num(uv[:, 1], nan=-1e6).reshape(n, n)
    src = (np.asarray(mask) != 0).astype(np.float32)
    return cv2.remap(src, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0.0)


def mask_from_canonical(texture, camera: Camera, frame: CanonicalFrame) -> np.ndarray:
    """(N, N) canonical texture on the plane facing ``camera`` -> (H, W) float32 image in ``camera``.

    The inverse of :func:`canonical_mask`: every image pixel's ray meets the canonical
    plane, and the texture is sampled bilinearly there.
    """
    import cv2

    w, h = camera.image_size
    u, v = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))
    px = np.stack([u.ravel(), v.ravel()], axis=1)
    vcam = frame.camera(camera.center)
    plane = Plane.through(frame.center, vcam.forward)
    hits = camera.intersect_plane(px, plane)
    tex_uv = vcam.project(np.nan_to_num(hits, nan=0.0)).astype(np.float32)
    tex_uv[~np.all(np.isfinite(hits), axis=1)] = -1e6
    mx, my = tex_uv[:, 0].reshape(h, w), tex_uv[:, 1].reshape(h, w)
    tex = np.asarray(texture, np.float32)
    return cv2.remap(tex, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0.0)
