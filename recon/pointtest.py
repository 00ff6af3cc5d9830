"""Is a world point inside the visual hull? A continuous test, finer than the voxels.

A point is inside when, in every camera, the mask interpolated bilinearly at its
projection is at least 1/2 (so the silhouette's edge is placed between pixels, not on
the pixel grid), it is above the floor (when given), and it lies in or next to an
occupied voxel of the chosen hull pieces (when given, so that the ghosts
:mod:`recon.components` dropped stay dropped). Distorted cameras are first turned into
ideal ones (:func:`recon.undistort.ideal_view`), as for carving; points outside a
camera's image or behind it get the outside policy's value.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from calib.camera import Camera
from calib.plane import Plane
from recon.grid import Grid
from recon.undistort import ideal_view, project_columns


class _View:
    """One ideal camera and its mask, padded by one pixel of the outside value."""

    def __init__(self, camera: Camera, mask, keep_outside: bool):
        self.camera, mask = ideal_view(camera, mask, keep_outside)
        self.keep = keep_outside
        self.w, self.h = self.camera.image_size
        self.padded = np.pad(np.asarray(mask, np.float32), 1, constant_values=float(keep_outside))

    def value(self, points) -> np.ndarray:
        """(N, 3) world -> (N,) float: the bilinear mask value at each projection."""
        return self.value_columns(np.ascontiguousarray(np.asarray(points, float).reshape(-1, 3).T))

    def value_columns(self, xyz) -> np.ndarray:
        """(3, N) world coordinates as rows -> (N,) float: the bilinear mask value at each projection."""
        u, v, z = project_columns(self.camera, xyz)
        with np.errstate(invalid="ignore"):
            u = np.clip(u, -1.0, self.w) + 1.0  # padded pixel coordinates
            v = np.clip(v, -1.0, self.h) + 1.0
        u0 = np.clip(np.floor(u).astype(np.int64), 0, self.w)
        v0 = np.clip(np.floor(v).astype(np.int64), 0, self.h)
        fu, fv = u - u0, v - v0
        p = self.padded
        val = ((1 - fv) * ((1 - fu) * p[v0, u0] + fu * p[v0, u0 + 1])
               + fv * ((1 - fu) * p[v0 + 1, u0] + fu * p[v0 + 1, u0 + 1]))
        return np.where(z > 1e-6, val, float(self.keep))


class HullTest:
    """Callable: (N, 3) world points -> (N,) bool inside the hull.

    Args:
        cameras, masks: the carving cameras and their (H, W) bool masks.
        keep_outside: the outside policy (True: a camera keeps points outside its image).
        floor: points below it are outside.
        occupancy, grid: (nx, ny, nz) bool voxels of the chosen pieces; points farther than
            one voxel from them are outside.
    """

    def __init__(self, cameras: list[Camera], masks, keep_outside: bool = True, floor: Plane | None = None,
                 occupancy=None, grid: Grid | None = None):
        self.views = [_View(c, m, keep_outside) for c, m in zip(cameras, masks)]
        self.floor = floor
        self.grid = grid
        self.occ = None if occupancy is None else np.asarray(occupancy, bool)

    def _near(self, pts) -> np.ndarray:
        """(N, 3) world -> (N,) bool: in or next to (26-neighbour) an occupied voxel.

        The occupancy is dilated by a voxel only over the box the points fall in (a thin slab at the
        feet, for :func:`recon.subject.contact_point`), not over the whole grid.
        """
        dims = np.array(self.occ.shape)
        idx = self.grid.index_of(pts)
        inside = np.all((idx >= 0) & (idx < dims), axis=1)
        out = np.zeros(len(pts), bool)
        if not inside.any():
            return out
        idx = idx[inside]
        lo, hi = idx.min(axis=0), idx.max(axis=0) + 1
        a, b = np.maximum(lo - 1, 0), np.minimum(hi + 1, dims)  # the box and its neighbours
        block = self.occ[a[0]:b[0], a[1]:b[1], a[2]:b[2]]
        near = ndimage.maximum_filter(np.pad(block, 1), size=3)[1:-1, 1:-1, 1:-1]
        q = idx - a
        out[inside] = near[q[:, 0], q[:, 1], q[:, 2]]
        return out

    def __call__(self, points) -> np.ndarray:
        pts = np.asarray(points, float).reshape(-1, 3)
        ok = np.ones(len(pts), bool)
        if self.floor is not None:
            ok &= self.floor.signed_distance(pts) >= 0
        if self.occ is not None:
            ok &= self._near(pts)
        xyz = np.ascontiguousarray(pts.T)
        for view in self.views:
            i = np.flatnonzero(ok)
            if len(i) == 0:
                break
            ok[i] = view.value_columns(xyz.take(i, axis=1)) >= 0.5
        return ok
