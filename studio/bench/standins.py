"""Stand-in subjects for the render demo, the render bench and tests.

A sphere occluder and a simple standing figure (feet on the floor, legs, torso, arms,
head); their exact canonical shadows come from :func:`recon.shadow.canonical_shadow`.
"""

from __future__ import annotations

import numpy as np

from studio.render.bpyutil import uv_sphere


def _merge(parts) -> tuple[np.ndarray, np.ndarray]:
    verts, faces, base = [], [], 0
    for v, f in parts:
        verts.append(v)
        faces.append(np.asarray(f) + base)
        base += len(v)
    return np.vstack(verts), np.vstack(faces).astype(np.int64)


def box(lo, hi) -> tuple[np.ndarray, np.ndarray]:
    """((8, 3) float, world; (12, 3) int): an axis-aligned closed box from ``lo`` to ``hi``."""
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    v = np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0],
                  [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]], float)
    f = [[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
         [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]]
    return v, np.array(f, np.int64)


def ellipsoid(center, radii, n_lon: int = 20, n_lat: int = 10):
    """((V, 3), (F, 3)): a closed ellipsoid with semi-axes ``radii`` (3,) metres."""
    v, f = uv_sphere((0, 0, 0), 1.0, n_lon, n_lat)
    return v * np.asarray(radii, float) + np.asarray(center, float), f


def sphere_subject(g, h: float, n_lon: int = 48, n_lat: int = 24):
    """A sphere of diameter ``0.6 h`` floating at the body centre above ``g`` (3,) world."""
    g = np.asarray(g, float)
    return uv_sphere(g + [0, 0, 0.5 * h], 0.3 * h, n_lon, n_lat)


def standing_figure(g, h: float = 1.75, facing_deg: float = 0.0):
    """A crude standing person ``h`` tall with both feet flat on the floor at ``g`` (3,) world.

    Feet are boxes whose soles lie on z = g_z; ``facing_deg`` turns the figure about Z.
    Proportions are rough human ones; the mesh is a union of closed parts.
    """
    s = h / 1.75
    parts = []
    for side in (-1, 1):
        y = 0.1 * side * s
        parts.append(box((-0.06 * s, y - 0.05 * s, 0.0), (0.2 * s, y + 0.05 * s, 0.07 * s)))  # foot
        parts.append(ellipsoid((0, y, 0.47 * s), (0.07 * s, 0.07 * s, 0.42 * s)))  # leg
        parts.append(ellipsoid((0, 0.23 * side * s, 1.15 * s), (0.05 * s, 0.05 * s, 0.3 * s)))  # arm
    parts.append(ellipsoid((0, 0, 1.15 * s), (0.12 * s, 0.19 * s, 0.32 * s)))  # torso
    parts.append(ellipsoid((0, 0, 1.62 * s), (0.1 * s, 0.085 * s, 0.13 * s)))  # head
    v, f = _merge(parts)
    v[:, 2] = np.clip(v[:, 2], 0.0, None)
    v[:, 2] = np.minimum(v[:, 2], h)
    a = np.radians(facing_deg)
    Rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    return v @ Rz.T + np.asarray(g, float), f
