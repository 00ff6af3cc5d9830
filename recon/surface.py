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
put it. On RobotExpressive Dance with 8 cameras this cut the hull's extra canonical
shadow from 5.7% to 5.2% of the true one (docs/bench/README.md).
"""

from __future__ import annotations

import numpy as np

from calib.camera import Camera
from recon.grid import Grid
from recon.undistort import ideal_view

_REMAP_WIDTH = 4096  # cv2.remap wants maps under 32767 rows: points go in rows of this many


class SilhouetteDistance:
    """Callable: (N, 3) world points -> (N,) float metres, positive inside the hull.

    Args:
        cameras, masks: the carving cameras and their (H, W) bool masks (distorted cameras are
            turned into ideal ones first, as for carving).
        keep_outside: the outside policy. True: a camera does not constrain points outside its
            image; False: it carves them.
    """

    def __init__(self, cameras: list[Camera], masks, keep_outside: bool = True):
        import cv2

        self.keep = keep_outside
        self.views = []
        for cam, mask in zip(cameras, masks):
            ideal, m = ideal_view(cam, mask, keep_outside)
            m = np.asarray(m, np.uint8)
            d_in = cv2.distanceTransform(m, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
            d_out = cv2.distanceTransform(1 - m, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
            sdf = np.where(m > 0, d_in - 0.5, 0.5 - d_out).astype(np.float32)  # 0 on the outline
            self.views.append((ideal, sdf, 0.5 * (ideal.K[0, 0] + ideal.K[1, 1])))

    def _one(self, camera: Camera, sdf, focal: float, points) -> np.ndarray:
        import cv2

        uv, z = camera.project_with_depth(points)
        n = len(uv)
        rows = -(-n // _REMAP_WIDTH)
        maps = np.zeros((2, rows * _REMAP_WIDTH), np.float32)
        maps[:, :n] = uv.T
        px = cv2.remap(sdf, maps[0].reshape(rows, -1), maps[1].reshape(rows, -1), cv2.INTER_LINEAR,
                       borderMode=cv2.BORDER_REPLICATE).ravel()[:n]
        h, w = sdf.shape
        seen = (z > 1e-6) & (uv[:, 0] >= -0.5) & (uv[:, 0] <= w - 0.5) & (uv[:, 1] >= -0.5) & (uv[:, 1] <= h - 0.5)
        return np.where(seen, px * np.maximum(z, 1e-6) / focal, np.inf if self.keep else -np.inf)

    def __call__(self, points) -> np.ndarray:
        p = np.asarray(points, float).reshape(-1, 3)
        d = np.full(len(p), np.inf)
        for camera, sdf, focal in self.views:
            d = np.minimum(d, self._one(camera, sdf, focal, p))
        return d


def surface_field(occupancy, grid: Grid, distance) -> np.ndarray:
    """(nx, ny, nz) float32 on ``grid``: the hull's signed distance in metres, clamped to a voxel.

    Args:
        occupancy: (nx, ny, nz) bool, the carved voxels (of the chosen pieces).
        distance: callable (N, 3) world -> (N,) metres, e.g. :class:`SilhouetteDistance`.

    Voxels away from the boundary get +-voxel; those on it get the clamped distance at their
    centre, with the sign of their occupancy.
    """
    from scipy import ndimage

    occ = np.asarray(occupancy, bool)
    v = grid.voxel_size
    field = np.where(occ, v, -v).astype(np.float32)
    edge = ndimage.binary_dilation(occ) & ~ndimage.binary_erosion(occ, border_value=0)
    idx = np.argwhere(edge)
    if len(idx):
        d = distance(grid.centers(idx))
        inside = occ[edge]
        field[edge] = np.where(inside, np.clip(d, 1e-3 * v, v), np.clip(d, -v, -1e-3 * v))
    return field
