"""Shadows of any mesh (the hull, or a synthetic sequence's true mesh) from a point light.

- :func:`canonical_shadow`: the canonical shadow of docs/design.md, the mesh's silhouette seen
  from the light L on the canonical plane (the canonical camera of
  :class:`calib.virtual.CanonicalFrame` at L), N x N texels.
- :func:`floor_shadow`: the shadow the mesh casts on the floor plane, as seen in a chosen
  camera: each vertex is projected through L onto the floor and the triangles filled
  in that camera's image.
"""

from __future__ import annotations

import numpy as np

from calib.camera import Camera
from calib.errors import InputError
from calib.plane import Plane
from calib.virtual import CanonicalFrame
from recon.raster import rasterize_silhouette


def canonical_shadow(vertices, faces, frame: CanonicalFrame, light) -> np.ndarray:
    """(V, 3) world vertices, (F, 3) faces, light (3,) world -> (N, N) bool canonical shadow (True = occluder)."""
    return rasterize_silhouette(vertices, faces, frame.camera(light, name="canonical shadow"))


def project_to_floor(vertices, light, floor: Plane) -> np.ndarray:
    """(V, 3) world -> (V, 3) world: where the ray from ``light`` through each vertex meets ``floor``.

    Vertices at or above the light's height over the floor cast no shadow there: NaN rows.
    """
    L = np.asarray(light, float).reshape(3)
    if floor.signed_distance(L[None])[0] <= 0:
        raise InputError(f"floor shadow: the light {L.tolist()} is not above the floor")
    v = np.asarray(vertices, float).reshape(-1, 3)
    hit = floor.intersect_rays(L, v - L)
    below = floor.signed_distance(v) < floor.signed_distance(L[None])[0]
    hit[~below] = np.nan
    return hit


def floor_shadow(vertices, faces, light, floor: Plane, camera: Camera) -> np.ndarray:
    """(V, 3) world vertices, (F, 3) faces, light (3,) -> (H, W) bool: the cast shadow on the floor in ``camera``.

    Triangles with a vertex that casts no floor shadow (above the light) are dropped.
    The shadow is not occluded by the subject itself: it is the floor region in shadow.
    """
    hit = project_to_floor(vertices, light, floor)
    f = np.asarray(faces, np.int64).reshape(-1, 3)
    f = f[np.all(np.isfinite(hit[f]).all(axis=2), axis=1)]
    return rasterize_silhouette(np.nan_to_num(hit), f, camera)
