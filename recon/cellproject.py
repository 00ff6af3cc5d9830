"""Classify axis-aligned boxes of voxels against one camera's silhouette, in bulk.

The camera is a pinhole without distortion (distorted cameras are first turned into
ideal ones with :func:`recon.undistort.ideal_view`). A box (a cell of the carving
octree) is given by the lattice index (see :mod:`recon.grid`) of its centre and a
bound on its half-extent. Its centre is projected, and a bound on how far any point of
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
    import cv2

    return cv2.integral(np.asarray(mask, bool).view(np.uint8), sdepth=cv2.CV_32S)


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
        self.sat_flat = summed_area(self.mask).ravel()
        self.keep_outside = keep_outside
        self.bilinear = support == "bilinear"
        self.w, self.h = camera.image_size
        self.padded = np.pad(self.mask, 1, constant_values=keep_outside).ravel()  # one-pixel policy border
        KR, Kt = camera.K @ camera.R, camera.K @ camera.t
        self.KR, self.R2 = KR, camera.R[2]
        # (3, 2n+1) per axis: contribution of each lattice coordinate to (u z, v z, z)
        self.terms = [(KR[:, a, None] * grid.lattice(a)[None]) for a in range(3)]
        self.terms[0] = self.terms[0] + Kt[:, None]
        self.terms = [t.astype(np.float32) for t in self.terms]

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

    def classify_boxes(self, qc, half: float) -> np.ndarray:
        """Boxes -> (M,) int8 OUT / IN / MIXED.

        Args:
            qc: (M, 3) int lattice indices of each box's centre.
            half: the boxes' largest half-extent in metres (a bound, per axis).
        """
        U, V, Z = self._homog(qc[:, 0], qc[:, 1], qc[:, 2])
        dz = half * float(np.abs(self.R2).sum())
        ok = Z - dz > NEAR
        zc = np.where(ok, Z, 1.0)
        zs = np.where(ok, Z - dz, 1.0) / half
        u, v = U / zc, V / zc
        (a0, a1, a2), (b0, b1, b2), (r0, r1, r2) = self.KR[0], self.KR[1], self.R2
        du = (np.abs(a0 - u * r0) + np.abs(a1 - u * r1) + np.abs(a2 - u * r2)) / zs
        dv = (np.abs(b0 - v * r0) + np.abs(b1 - v * r1) + np.abs(b2 - v * r2)) / zs
        off = 0.0 if self.bilinear else 0.5
        i0, j0 = np.floor(u - du + off), np.floor(v - dv + off)
        i1, j1 = np.floor(u + du + off) + self.bilinear, np.floor(v + dv + off) + self.bilinear
        status = self._box_status(i0, i1, j0, j1)
        status[~ok] = MIXED
        status[Z + dz <= NEAR] = IN if self.keep_outside else OUT  # wholly behind the camera
        return status

    def _box_status(self, i0, i1, j0, j1) -> np.ndarray:
        """Pixel boxes (M,) float inclusive bounds -> (M,) int8 status from the summed-area table."""
        w, h = self.w, self.h
        i0, i1, j0, j1 = (np.clip(x, -_FAR, _FAR) for x in (i0, i1, j0, j1))
        a0, a1 = np.clip(i0, 0, w).astype(np.int32), np.clip(i1 + 1, 0, w).astype(np.int32)
        b0, b1 = np.clip(j0, 0, h).astype(np.int32) * (w + 1), np.clip(j1 + 1, 0, h).astype(np.int32) * (w + 1)
        s = self.sat_flat
        count = (s.take(b1 + a1) - s.take(b0 + a1) - s.take(b1 + a0) + s.take(b0 + a0)).astype(np.float64)
        area = (i1 - i0 + 1) * (j1 - j0 + 1)
        if self.keep_outside:
            count += area - (a1 - a0) * ((b1 - b0) // (w + 1))
        status = np.full(len(i0), MIXED, np.int8)
        status[count <= 0] = OUT
        status[count >= area] = IN
        return status


class FloorClassifier:
    """The half-space above ``floor`` as a classifier with :class:`CellProjector`'s interface."""

    def __init__(self, floor, grid: Grid):
        self.normal, self.offset = floor.normal, floor.offset
        self.lattice = [grid.lattice(a) for a in range(3)]

    def _distance(self, qx, qy, qz):
        n, lat = self.normal, self.lattice
        return n[0] * lat[0][qx] + n[1] * lat[1][qy] + n[2] * lat[2][qz] - self.offset

    def classify_points(self, qx, qy, qz) -> np.ndarray:
        """(M,) lattice indices -> (M,) bool: on or above the floor."""
        return self._distance(qx, qy, qz) >= 0

    def classify_boxes(self, qc, half: float) -> np.ndarray:
        """(M, 3) box centres, half-extent bound -> (M,) int8 OUT (below) / IN (above) / MIXED."""
        d = self._distance(qc[:, 0], qc[:, 1], qc[:, 2])
        r = half * float(np.abs(self.normal).sum())
        status = np.full(len(d), MIXED, np.int8)
        status[d + r < 0] = OUT
        status[d - r >= 0] = IN
        return status
