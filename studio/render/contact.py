"""Contact shadows: does a shadow reach the floor right next to the feet?

The floor around the feet is sampled on a fine grid; the points that lie within
``reach`` metres of the mesh (but not under it) form a ring around the soles. A good
canonical shadow darkens that ring wherever the true mesh's own shadow does.
"""

from __future__ import annotations

import numpy as np


def floor_ring(vertices, faces, reach: float = 0.02, step: float = 0.002, floor_z: float = 0.0,
               under: float = 0.001) -> np.ndarray:
    """(M, 3) float, world: floor points within ``reach`` m of the mesh ((V, 3) world, (F, 3)).

    Grid spacing ``step`` m over the box of the vertices lower than ``reach``; points
    closer than ``under`` m (beneath the soles) are left out.
    """
    import open3d as o3d

    v = np.asarray(vertices, float)
    low = v[v[:, 2] < floor_z + reach]
    if len(low) == 0:
        return np.zeros((0, 3))
    lo, hi = low[:, :2].min(0) - reach, low[:, :2].max(0) + reach
    xs, ys = np.arange(lo[0], hi[0], step), np.arange(lo[1], hi[1], step)
    X, Y = np.meshgrid(xs, ys)
    pts = np.c_[X.ravel(), Y.ravel(), np.full(X.size, floor_z)]
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(v.astype(np.float32)), o3d.core.Tensor(np.asarray(faces, np.uint32)))
    d = scene.compute_distance(o3d.core.Tensor(pts.astype(np.float32))).numpy()
    return pts[(d > under) & (d <= reach)]


def contact_coverage(ring_true, ring_test) -> float:
    """Fraction of the ring points in the true shadow ((M,) bool) that the tested shadow ((M,) bool) covers."""
    t = np.asarray(ring_true, bool)
    return 1.0 if not t.any() else float(np.count_nonzero(t & np.asarray(ring_test, bool)) / np.count_nonzero(t))
