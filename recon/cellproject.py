"""Classify axis-aligned boxes of voxels against one camera's silhouette, in bulk.

The camera is a pinhole without distortion (distorted cameras are first turned into
ideal ones with :func:`recon.undistort.ideal_view`). A box (a cell of the carving
octree) is given by its centre in the grid frame (world minus ``grid.origin``, float32)
and a bound on its half-extent. Its centre is projected, and a bound on how far any
point of the box can land from it (first-order exact for a pinhole: the box's
half-extents times the projection's sensitivity, divided by the box's nearest depth)
gives a pixel box that contains the whole projected box. That pixel box is looked up in
the mask's summed-area table: no mask pixel -> OUTSIDE, all mask pixels -> INSIDE, else
MIXED. The bound is conservative, so OUTSIDE and INSIDE are never wrong; a loose bound
only makes more cells MIXED.

Pixels outside the image count as silhouette ("keep": that camera cannot say) or as
background ("carve").

Speed: everything is float32 element-wise arithmetic on the cells a camera still has to
test. Gathers (``take``, fancy indexing) cost about ten times an arithmetic pass in
numpy, so the only ones per test are the four summed-area lookups.
"""

from __future__ import annotations

import numpy as np

from calib.camera import Camera
from recon.grid import Grid

OUT, IN, MIXED = 0, 1, 2
NEAR = 1e-6


def summed_area(mask) -> np.ndarray:
    """(H, W) bool -> (H + 1, W + 1) int32 summed-area table (row/column 0 are zeros)."""
    import cv2

    mask = np.asarray(mask, bool)
    if mask.size == 0:
        return np.zeros((mask.shape[0] + 1, mask.shape[1] + 1), np.int32)
    return cv2.integral(mask.view(np.uint8), sdepth=cv2.CV_32S)


class CellProjector:
    """One pinhole camera + its mask, ready to classify cells of ``grid``.

    Args:
        camera: a camera without distortion.
        mask: (H, W) bool, subject = True, the camera's image size.
        grid: the voxel grid whose frame the cell centres use.
        keep_outside: True to treat pixels outside the image as silhouette.
        support: "nearest" (a point covers the pixel it rounds to) or "bilinear" (a point
            covers the 2 x 2 pixels around it, like a bilinear lookup > 0, as in open3d).
    """

    def __init__(self, camera: Camera, mask, grid: Grid, keep_outside: bool = True, support: str = "nearest"):
        if camera.has_distortion:
            raise ValueError("CellProjector needs an undistorted camera (see recon.undistort.ideal_view)")
        self.camera = camera
        self.mask = np.ascontiguousarray(mask, dtype=bool)
        self.box = _bounding_box(self.mask)
        x0, x1, y0, y1 = self.box
        self.sat_flat = summed_area(self.mask[y0:y1, x0:x1]).ravel()  # the mask's box only: smaller, faster
        self.keep_outside = keep_outside
        self.bilinear = support == "bilinear"
        self.w, self.h = camera.image_size
        self._padded = None
        KR = camera.K @ camera.R
        self.KR, self.R2 = KR.astype(np.float32), camera.R[2].astype(np.float32)
        self.h0 = (KR @ grid.origin + camera.K @ camera.t).astype(np.float32)  # (u z, v z, z) at the grid origin
        self.r2_norm1 = float(np.abs(camera.R[2]).sum())

    @property
    def padded(self) -> np.ndarray:
        """((H + 2) * (W + 2),) bool: the mask with a one-pixel border of the outside policy's value."""
        if self._padded is None:
            self._padded = np.pad(self.mask, 1, constant_values=self.keep_outside).ravel()
        return self._padded

    def _homog(self, x, y, z):
        """(M,) float32 grid-frame points -> (u z, v z, z): three (M,) float32."""
        out, tmp = [], np.empty_like(x)
        for (a, b, c), h in zip(self.KR, self.h0):
            s = np.multiply(x, a)
            s += h
            s += np.multiply(y, b, out=tmp)
            s += np.multiply(z, c, out=tmp)
            out.append(s)
        return out

    def classify_points(self, x, y, z) -> np.ndarray:
        """(M,) float32 grid-frame sample points -> (M,) bool: on the mask (nearest pixel).

        Points outside the image or behind the camera get the outside policy's value.
        """
        U, V, Z = self._homog(x, y, z)
        behind = Z <= NEAR
        Z = np.where(behind, 1.0, Z)
        i = np.floor(np.clip(U / Z, -2.0, self.w) + 1.5).astype(np.int32)  # +1: the padded border
        j = np.floor(np.clip(V / Z, -2.0, self.h) + 1.5).astype(np.int32)
        flat = j * (self.w + 2) + i
        flat[behind] = 0
        return self.padded[flat]

    def _spread(self, u, row, zs):
        """(M,) float32 projected coordinate -> (M,) float32 bound on its change over the box.

        ``sum_k |KR[row, k] - u R2[k]| / zs``: how far ``u`` moves per metre of box half-extent.
        """
        (a0, a1, a2), (r0, r1, r2) = self.KR[row], self.R2
        acc = np.multiply(u, r0)
        np.subtract(a0, acc, out=acc)
        np.abs(acc, out=acc)
        tmp = np.empty_like(acc)
        for a, r in ((a1, r1), (a2, r2)):
            np.multiply(u, r, out=tmp)
            np.subtract(a, tmp, out=tmp)
            np.abs(tmp, out=tmp)
            acc += tmp
        acc /= zs
        return acc

    def _pixel_range(self, u, du):
        """(M,) float32 centre and spread -> inclusive float pixel bounds (lo, hi) of the support."""
        lo = np.subtract(u, du)
        hi = np.add(u, du)
        if not self.bilinear:
            lo += 0.5
            hi += 0.5
        np.floor(lo, out=lo)
        np.floor(hi, out=hi)
        if self.bilinear:
            hi += 1.0
        return lo, hi

    def classify_boxes(self, x, y, z, half: float) -> np.ndarray:
        """Boxes -> (M,) int8 OUT / IN / MIXED.

        Args:
            x, y, z: (M,) float32 box centres, grid frame (world minus ``grid.origin``).
            half: the boxes' largest half-extent in metres (a bound, per axis).
        """
        U, V, Z = self._homog(x, y, z)
        dz = half * self.r2_norm1
        zs = Z - dz
        ok = zs > NEAR
        all_ok = bool(ok.all())
        if not all_ok:
            Z = np.where(ok, Z, 1.0)
            zs = np.where(ok, zs, 1.0)
        zs /= half
        U /= Z
        V /= Z
        i0, i1 = self._pixel_range(U, self._spread(U, 0, zs))
        j0, j1 = self._pixel_range(V, self._spread(V, 1, zs))
        status = self._box_status(i0, i1, j0, j1)
        if not all_ok:
            status[~ok] = MIXED
            status[Z + dz <= NEAR] = IN if self.keep_outside else OUT  # wholly behind the camera
        return status

    def _box_status(self, i0, i1, j0, j1) -> np.ndarray:
        """Pixel boxes (M,) float32 inclusive bounds -> (M,) int8 status from the summed-area table.

        Integer logic: ``count`` mask pixels among the box's ``area`` in-image pixels; the box
        is ``full`` when it lies wholly in the image. Out-of-image pixels count as silhouette
        with "keep", as background with "carve".
        """
        w, h = self.w, self.h
        i1 += 1  # exclusive ends from here on
        j1 += 1
        full = len(i0) == 0 or (i0.min() >= 0 and j0.min() >= 0 and i1.max() <= w and j1.max() <= h)
        if full:
            area = ((i1 - i0) * (j1 - j0)).astype(np.int32)
        else:  # some boxes leave the image
            full = (i0 >= 0) & (j0 >= 0) & (i1 <= w) & (j1 <= h)
            area = ((np.clip(i1, 0, w) - np.clip(i0, 0, w)) * (np.clip(j1, 0, h) - np.clip(j0, 0, h))).astype(np.int32)
        count = self._count(i0, i1, j0, j1)
        status = np.full(len(i0), MIXED, np.int8)
        if self.keep_outside:
            status[(count == 0) & full] = OUT
            status[count >= area] = IN
        else:
            status[count == 0] = OUT
            status[(count >= area) & full] = IN
        return status

    def _count(self, i0, i1, j0, j1) -> np.ndarray:
        """(M,) float32 pixel boxes [i0, i1) x [j0, j1), modified in place -> (M,) int32 mask pixels in them."""
        x0, x1, y0, y1 = self.box
        for a, o, n in ((i0, x0, x1 - x0), (i1, x0, x1 - x0), (j0, y0, y1 - y0), (j1, y0, y1 - y0)):
            a -= o  # into the mask box's frame, clipped to it
            np.maximum(a, 0, out=a)
            np.minimum(a, n, out=a)
        a0, a1, b0, b1 = (v.astype(np.int32) for v in (i0, i1, j0, j1))
        b0 *= x1 - x0 + 1
        b1 *= x1 - x0 + 1
        s = self.sat_flat
        count = s.take(b1 + a1)
        count -= s.take(b0 + a1)
        count -= s.take(b1 + a0)
        count += s.take(b0 + a0)
        return count


def _bounding_box(mask) -> tuple[int, int, int, int]:
    """(H, W) bool -> (x0, x1, y0, y1): the half-open pixel box of its True pixels ((0, 0, 0, 0) if none)."""
    cols, rows = np.flatnonzero(mask.any(axis=0)), np.flatnonzero(mask.any(axis=1))
    if len(cols) == 0:
        return 0, 0, 0, 0
    return int(cols[0]), int(cols[-1]) + 1, int(rows[0]), int(rows[-1]) + 1


class FloorClassifier:
    """The half-space above ``floor`` as a classifier with :class:`CellProjector`'s interface."""

    def __init__(self, floor, grid: Grid):
        self.normal = np.asarray(floor.normal, float)
        self.d0 = float(self.normal @ grid.origin - floor.offset)  # signed distance at the grid origin

    def _distance(self, x, y, z):
        n = self.normal
        return n[0] * x.astype(float) + n[1] * y.astype(float) + n[2] * z.astype(float) + self.d0

    def classify_points(self, x, y, z) -> np.ndarray:
        """(M,) float32 grid-frame points -> (M,) bool: on or above the floor."""
        return self._distance(x, y, z) >= 0

    def classify_boxes(self, x, y, z, half: float) -> np.ndarray:
        """(M,) float32 grid-frame box centres, half-extent bound -> (M,) int8 OUT (below) / IN (above) / MIXED."""
        d = self._distance(x, y, z)
        r = half * float(np.abs(self.normal).sum())
        status = np.full(len(d), MIXED, np.int8)
        status[d + r < 0] = OUT
        status[d - r >= 0] = IN
        return status
