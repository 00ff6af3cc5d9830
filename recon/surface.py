"""Where between the voxels does the hull's surface lie? Signed distances from the silhouettes.

A voxel is in the hull when its centre projects inside every mask, so the binary
occupancy only knows the surface to within a voxel, and marching cubes on it puts the
surface halfway between an inside and an outside centre. The silhouettes know more: a
point's signed distance to a mask's outline (pixels, positive inside), times its depth
over the focal length, is roughly its distance in metres to that camera's silhouette
cone, and the minimum over the cameras is roughly its distance to the hull's surface.
:func:`surface_field` samples that at the voxel centres on either side of the boundary,
keeps each sample's sign equal to its voxel's occupancy (so the topology is the
carving's), clamps it to one voxel, and hands it to marching cubes
(:func:`recon.mesh.marching_cubes`), which then places the surface where the silhouettes
put it. Measured gains: tests/recon/test_surface.py (a sphere) and docs/bench/recon.md.
"""

from __future__ import annotations

import numpy as np

from calib.camera import Camera
from recon.grid import Grid
from recon.undistort import ideal_view, project_columns

_REMAP_WIDTH = 4096  # cv2.remap wants maps under 32767 rows: points go in rows of this many


def pixel_sdf(mask, reach: int = 16) -> np.ndarray:
    """(H, W) bool -> (H, W) float32 signed distance to the outline in pixels (positive inside).

    Zero on the outline, between the last inside and the first outside pixel centre. Only the
    mask's bounding box widened by ``reach`` pixels is measured; beyond it the value is ``-reach``
    (the callers clamp to much less).
    """
    import cv2

    m = np.asarray(mask, bool)
    sdf = np.full(m.shape, -float(reach), np.float32)
    rows, cols = np.flatnonzero(m.any(axis=1)), np.flatnonzero(m.any(axis=0))
    if len(rows) == 0:
        return sdf
    r0, r1 = max(rows[0] - reach, 0), min(rows[-1] + reach + 1, m.shape[0])
    c0, c1 = max(cols[0] - reach, 0), min(cols[-1] + reach + 1, m.shape[1])
    box = m[r0:r1, c0:c1].astype(np.uint8)
    d_in = cv2.distanceTransform(box, cv2.DIST_L2, cv2.DIST_MASK_5)
    d_out = cv2.distanceTransform(1 - box, cv2.DIST_L2, cv2.DIST_MASK_5)
    sdf[r0:r1, c0:c1] = np.maximum(np.where(box > 0, d_in - 0.5, 0.5 - d_out), -reach)
    return sdf


def _boundary(occ) -> np.ndarray:
    """(nx, ny, nz) bool -> the voxels with an axis neighbour of the other state (what marching
    cubes interpolates between)."""
    edge = np.zeros_like(occ)
    for axis in range(3):
        a = [slice(None)] * 3
        b = [slice(None)] * 3
        a[axis], b[axis] = slice(1, None), slice(None, -1)
        diff = occ[tuple(a)] != occ[tuple(b)]
        edge[tuple(a)] |= diff
        edge[tuple(b)] |= diff
    return edge


class SilhouetteDistance:
    """Callable: (N, 3) world points -> (N,) float metres, positive inside the hull.

    Args:
        cameras, masks: the carving cameras and their (H, W) bool masks (distorted cameras are
            turned into ideal ones first, as for carving).
        keep_outside: the outside policy. True: a camera does not constrain points outside its
            image; False: it carves them.
    """

    def __init__(self, cameras: list[Camera], masks, keep_outside: bool = True):
        self.keep = keep_outside
        self.views = []
        for cam, mask in zip(cameras, masks):
            ideal, m = ideal_view(cam, mask, keep_outside)
            self.views.append((ideal, pixel_sdf(m), 0.5 * (ideal.K[0, 0] + ideal.K[1, 1])))

    def _one(self, camera: Camera, sdf, focal: float, xyz) -> np.ndarray:
        """(3, N) world coordinates as rows -> (N,) metres to this camera's silhouette cone."""
        import cv2

        u, v, z = project_columns(camera, xyz)
        n = len(u)
        rows = -(-n // _REMAP_WIDTH)
        maps = np.zeros((2, rows * _REMAP_WIDTH), np.float32)
        maps[0, :n] = u
        maps[1, :n] = v
        px = cv2.remap(sdf, maps[0].reshape(rows, -1), maps[1].reshape(rows, -1), cv2.INTER_LINEAR,
                       borderMode=cv2.BORDER_REPLICATE).ravel()[:n]
        h, w = sdf.shape
        seen = (z > 1e-6) & (u >= -0.5) & (u <= w - 0.5) & (v >= -0.5) & (v <= h - 0.5)
        return np.where(seen, px * np.maximum(z, 1e-6) / focal, np.inf if self.keep else -np.inf)

    def __call__(self, points) -> np.ndarray:
        xyz = np.ascontiguousarray(np.asarray(points, float).reshape(-1, 3).T)
        d = np.full(xyz.shape[1], np.inf)
        for camera, sdf, focal in self.views:
            np.minimum(d, self._one(camera, sdf, focal, xyz), out=d)
        return d


def surface_field(occupancy, grid: Grid, distance) -> np.ndarray:
    """(nx, ny, nz) float32 on ``grid``: the hull's signed distance in metres, clamped to a voxel.

    Args:
        occupancy: (nx, ny, nz) bool, the carved voxels (of the chosen pieces).
        distance: callable (N, 3) world -> (N,) metres, e.g. :class:`SilhouetteDistance`.

    Voxels away from the boundary get +-voxel; those on it get the clamped distance at their
    centre, with the sign of their occupancy.
    """
    occ = np.asarray(occupancy, bool)
    v = grid.voxel_size
    field = np.where(occ, np.float32(v), np.float32(-v))
    edge = _boundary(occ)
    for axis in range(3):  # occupied voxels on the grid's faces border the empty padding
        for end in (0, -1):
            face = [slice(None)] * 3
            face[axis] = end
            edge[tuple(face)] |= occ[tuple(face)]
    flat = np.flatnonzero(edge)
    if len(flat):
        idx = np.stack(np.unravel_index(flat, occ.shape), axis=1)
        d = distance(grid.centers(idx))
        inside = occ.ravel()[flat]
        field.ravel()[flat] = np.where(inside, np.clip(d, 1e-3 * v, v), np.clip(d, -v, -1e-3 * v))
    return field
