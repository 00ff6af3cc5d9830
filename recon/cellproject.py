"""Classify axis-aligned boxes of voxels against one camera's silhouette, in bulk.

The camera is a pinhole without distortion (distorted cameras are first turned into
ideal ones with :func:`recon.undistort.ideal_view`). A box (a cell of the carving
octree) is given by the lattice indices (see :mod:`recon.grid`) of its lowest and
highest sample points. Its centre is projected, and a bound on how far any point of
the box can land from it (first-order exact for a pinhole: the box's half-extents times
the projection's sensitivity, divided by the box's nearest depth) gives a pixel box
that contains the whole projected box. That pixel box is looked up in the mask's
summed-area table: no mask pixel -> OUTSIDE, all mask pixels -> INSIDE, else MIXED.
The bound is conservative, so OUTSIDE and INSIDE are never wrong; a loose bound only
makes more cells MIXED.

Pixels outside the image count as silhouette ("keep": that camera cannot say) or as
background ("carve").
"""

from __future__ import annotations

import numpy as np

from calib.camera import Camera
from recon.grid import Grid

OUT, IN, MIXED = 0, 1, 2
NEAR = 1e-6
_FAR = 1e7


def summed_area(mask) -> np.ndarray:
    """(H, W) bool -> (H + 1, W + 1) int32 summed-area table (row/column 0 are zeros)."""
    m = np.asarray(mask, bool)
    sat = np.zeros((m.shape[0] + 1, m.shape[1] + 1), np.int32)
    np.cumsum(np.cumsum(m, axis=0, dtype=np.int32), axis=1, out=sat[1:, 1:])
    return sat


class CellProjector:
    """One pinhole camera + its mask, ready to classify cells of ``grid``.

    Args:
        camera: a camera without distortion.
        mask: (H, W) bool, subject = True, the camera's image size.
        grid: the voxel grid whose lattice the cells use.
        keep_outside: True to treat pixels outside the image as silhouette.
        support: "nearest" (a point covers the pixel it rounds to) or "bilinear" (a point
            covers the 2 x 2 pixels around it, like a bilinear lookup > 0, as in open3d).
    """

    def __init__(self, camera: Camera, mask, grid: Grid, keep_outside: bool = True, support: str = "nearest"):
        if camera.has_distortion:
            raise ValueError("CellProjector needs an undistorted camera (see recon.undistort.ideal_view)")
        self.camera = camera
        self.mask = np.ascontiguousarray(mask, dtype=bool)
        self.sat = summed_area(self.mask)
        self.keep_outside = keep_outside
        self.bilinear = support == "bilinear"
        self.w, self.h = camera.image_size
        self.padded = np.pad(self.mask, 1, constant_values=keep_outside).ravel()  # one-pixel policy border
        KR, Kt = camera.K @ camera.R, camera.K @ camera.t
        self.KR, self.R2 = KR, camera.R[2]
        self.half = 0.25 * grid.voxel_size  # metres per lattice step / 2
        # (3, 2n+1) per axis: contribution of each lattice coordinate to (u z, v z, z)
        self.terms = [(KR[:, a, None] * grid.lattice(a)[None]) for a in range(3)]
        self.terms[0] = self.terms[0] + Kt[:, None]

    def _homog(self, qx, qy, qz):
        tx, ty, tz = self.terms
        return (tx[0, qx] + ty[0, qy] + tz[0, qz], tx[1, qx] + ty[1, qy] + tz[1, qz],
                tx[2, qx] + ty[2, qy] + tz[2, qz])

    def classify_points(self, qx, qy, qz) -> np.ndarray:
        """(M,) int lattice indices of single sample points -> (M,) bool: on the mask (nearest pixel).

        Points outside the image or behind the camera get the outside policy's value.
        """
        U, V, Z = self._homog(qx, qy, qz)
        behind = Z <= NEAR
        Z = np.where(behind, 1.0, Z)
        i = np.floor(np.clip(U / Z, -2.0, self.w) + 1.5).astype(np.int32)  # +1: the padded border
        j = np.floor(np.clip(V / Z, -2.0, self.h) + 1.5).astype(np.int32)
        flat = j * (self.w + 2) + i
        flat[behind] = 0
        return self.padded[flat]

    def classify_boxes(self, qlo, qhi) -> np.ndarray:
        """(M, 3) int lattice indices of each box's low and high samples -> (M,) int8 OUT / IN / MIXED."""
        qc = (qlo + qhi) // 2
        U, V, Z = self._homog(qc[:, 0], qc[:, 1], qc[:, 2])
        hs = (qhi - qlo) * self.half  # (M, 3) half-extents in metres
        dz = hs @ np.abs(self.R2)
        zmin = Z - dz
        ok = zmin > NEAR
        zs = np.where(ok, zmin, 1.0)
        u, v = U / np.where(ok, Z, 1.0), V / np.where(ok, Z, 1.0)
        du = (np.abs(self.KR[0][None] - u[:, None] * self.R2[None]) * hs).sum(1) / zs
        dv = (np.abs(self.KR[1][None] - v[:, None] * self.R2[None]) * hs).sum(1) / zs
        if self.bilinear:
            i0, i1 = np.floor(u - du), np.floor(u + du) + 1
            j0, j1 = np.floor(v - dv), np.floor(v + dv) + 1
        else:
            i0, i1 = np.floor(u - du + 0.5), np.floor(u + du + 0.5)
            j0, j1 = np.floor(v - dv + 0.5), np.floor(v + dv + 0.5)
        status = self._box_status(*(np.clip(a, -_FAR, _FAR) for a in (i0, i1, j0, j1)))
        status[~ok] = MIXED
        status[Z + dz <= NEAR] = IN if self.keep_outside else OUT  # wholly behind the camera
        return status

    def _box_status(self, i0, i1, j0, j1) -> np.ndarray:
        """Pixel boxes (M,) float inclusive bounds -> (M,) int8 status from the summed-area table."""
        ci0, ci1 = np.maximum(i0, 0), np.minimum(i1, self.w - 1)
        cj0, cj1 = np.maximum(j0, 0), np.minimum(j1, self.h - 1)
        valid = (ci1 >= ci0) & (cj1 >= cj0)
        a0, a1 = ci0.astype(np.int64).clip(0, self.w), (ci1 + 1).astype(np.int64).clip(0, self.w)
        b0, b1 = cj0.astype(np.int64).clip(0, self.h), (cj1 + 1).astype(np.int64).clip(0, self.h)
        s = self.sat
        count = (s[b1, a1] - s[b0, a1] - s[b1, a0] + s[b0, a0]).astype(np.float64)
        count[~valid] = 0
        area = (i1 - i0 + 1) * (j1 - j0 + 1)
        if self.keep_outside:
            count += area - np.where(valid, (ci1 - ci0 + 1) * (cj1 - cj0 + 1), 0.0)
        status = np.full(len(i0), MIXED, np.int8)
        status[count <= 0] = OUT
        status[count >= area] = IN
        return status
