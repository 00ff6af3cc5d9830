"""Baseline (a): shadows by planar homography (paper Sec. 4.1), in canonical space.

The subject is a flat cut-out: the camera's mask pasted on a vertical billboard that
stands at the floor contact point g and faces the camera (its bounding box spans the
floor to the head). Its shadow from the light L is a plane-to-plane map, i.e. the
4-point homography of the paper (the mask's bounding box on the billboard to the
receiving plane through L). For scoring we receive it on the canonical shadow plane:
for every canonical texel, the ray from L meets the billboard, the hit is projected
into the camera (with distortion) and the mask is sampled there.
"""

from __future__ import annotations

import numpy as np

from calib.camera import Camera
from calib.plane import Plane
from calib.virtual import CanonicalFrame
from studio.canonical.canonicalize import texel_points


def billboard_plane(camera: Camera, frame: CanonicalFrame) -> Plane:
    """The vertical plane through g facing the camera (normal = horizontal part of C - g)."""
    up = frame.up
    d = camera.center - frame.g
    d = d - (d @ up) * up
    if np.linalg.norm(d) < 1e-9:  # camera straight above: face its forward axis instead
        d = -camera.forward - (-camera.forward @ up) * up
    return Plane.through(frame.g, d)


def planar_shadow(mask, camera: Camera, frame: CanonicalFrame, light) -> np.ndarray:
    """(H, W) mask of ``camera`` -> (N, N) float32 in [0, 1]: baseline (a)'s canonical shadow from ``light`` (3,)."""
    import cv2

    L = np.asarray(light, float)
    pts = texel_points(frame, L)
    hits = billboard_plane(camera, frame).intersect_rays(L, pts - L)
    ok = np.all(np.isfinite(hits), axis=1)
    uv = np.full((len(pts), 2), -1e6, np.float32)
    if ok.any():
        uv[ok] = camera.project(hits[ok])
    uv = np.nan_to_num(uv, nan=-1e6)
    n = frame.n
    src = (np.asarray(mask) != 0).astype(np.float32)
    return cv2.remap(src, uv[:, 0].reshape(n, n), uv[:, 1].reshape(n, n), cv2.INTER_LINEAR,
                     borderMode=cv2.BORDER_CONSTANT, borderValue=0.0)
