"""Baseline (b): an inflated silhouette, in canonical space (not in the paper).

Baseline (a) treats the subject as a flat cut-out, so its shadow collapses to a line when
the light is 90 degrees from the camera. Here the cut-out gets a thickness instead: the
canonical mask is stood up on baseline (a)'s vertical billboard (through g, facing the
camera), and every mask texel becomes a segment along its camera ray, centred on the
billboard, whose half-length is ``thickness`` times the texel's distance to the mask's
outline. The volume is symmetric in depth about the billboard; with thickness 1 a disc
inflates to a double cone inscribed in the sphere, and a band of width 2r to a prism of
half-depth r on its centre line. Its shadow is those points seen from the light, on the
canonical shadow plane (``frame.camera(L)``).

It needs no training and knows nothing about human shape, so it is the reference for
characters unlike the training bodies. Conventions: :mod:`calib.camera`.
"""

from __future__ import annotations

import numpy as np

from calib.virtual import CanonicalFrame
from studio.canonical.canonicalize import texel_points

THICKNESS = 1.8  # half-depth / distance to the outline; chosen on the training split (docs/cnn/README.md)
STEP = 0.7  # sample spacing along a ray, in texels


def outline_distance(canon) -> np.ndarray:
    """(N, N) canonical mask in [0, 1] -> (N, N) float32: texels to the nearest background texel (0 outside).

    The texture's border counts as background, so a mask touching it is closed there.
    """
    import cv2

    m = (np.asarray(canon) > 0.5).astype(np.uint8)
    return cv2.distanceTransform(np.pad(m, 1), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)[1:-1, 1:-1]


def inflated_points(canon, camera_center, frame: CanonicalFrame, thickness: float = THICKNESS) -> np.ndarray:
    """(N, N) canonical mask of the camera at ``camera_center`` (3,) world -> (M, 3) float, world.

    The sample points of the inflated silhouette: every mask texel's ray from the camera,
    met with the vertical billboard through g, then sampled every ``STEP`` texels over
    +/- ``thickness`` x its outline distance (scaled to the billboard's depth).
    """
    C = np.asarray(camera_center, float)
    n = frame.n
    dist = outline_distance(canon)
    rows, cols = np.nonzero(dist > 0)
    if rows.size == 0:
        return np.zeros((0, 3))
    plane_pts = texel_points(frame, C).reshape(n, n, 3)[rows, cols]
    rays = plane_pts - C
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    facing = _billboard_normal(C, frame)
    depth = ((frame.g - C) @ facing) / (rays @ facing)  # along each ray to the billboard
    texel_m = frame.side / n * depth / np.linalg.norm(frame.center - C)
    half = thickness * dist[rows, cols] * texel_m
    return _segment_samples(C + depth[:, None] * rays, rays, half, STEP * texel_m)


def _billboard_normal(camera_center, frame: CanonicalFrame) -> np.ndarray:
    """(3,) unit horizontal direction from the camera towards g (the billboard's normal)."""
    d = frame.g - camera_center
    d = d - (d @ frame.up) * frame.up
    norm = np.linalg.norm(d)
    if norm < 1e-9:  # camera straight above g: any horizontal axis will do
        d = np.cross(frame.up, [1.0, 0.0, 0.0] if abs(frame.up[0]) < 0.9 else [0.0, 1.0, 0.0])
        norm = np.linalg.norm(d)
    return d / norm


def _segment_samples(mid, dirs, half, step) -> np.ndarray:
    """(K, 3) midpoints, (K, 3) unit directions, (K,) half-lengths, (K,) spacings -> (M, 3) points."""
    counts = np.ceil(2 * half / step).astype(int) + 1
    owner = np.repeat(np.arange(len(mid)), counts)
    index = np.arange(owner.size) - np.repeat(np.cumsum(counts) - counts, counts)
    frac = index / np.maximum(counts[owner] - 1, 1)
    offset = np.where(counts[owner] > 1, half[owner] * (2 * frac - 1), 0.0)
    return mid[owner] + offset[:, None] * dirs[owner]


def inflated_shadow(canon, camera_center, frame: CanonicalFrame, light,
                    thickness: float = THICKNESS) -> np.ndarray:
    """(N, N) canonical mask -> (N, N) float32 in {0, 1}: baseline (b)'s canonical shadow from ``light`` (3,) world."""
    import cv2

    n = frame.n
    out = np.zeros((n, n), np.uint8)
    pts = inflated_points(canon, camera_center, frame, thickness)
    if len(pts):
        uv = np.rint(frame.camera(light).project(pts))
        ok = np.all(np.isfinite(uv), axis=1)
        uv = uv[ok].astype(int)
        ok = np.all((uv >= 0) & (uv < n), axis=1)
        out[uv[ok, 1], uv[ok, 0]] = 1
        out = cv2.morphologyEx(out, cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8))
    return out.astype(np.float32)
