"""Which connected pieces of a carved hull are the subject: keep the pieces the silhouettes need.

A character need not be one connected solid (RobotExpressive is 63 separate parts: its
hands and feet float free of its limbs), so "keep the largest component" throws real
parts away. A *ghost* (phantom volume: a region inside every silhouette cone that holds
no real part) is never needed by the silhouettes: in every camera it projects inside
the silhouette, which the real parts' hulls already cover. So a piece is kept when, in
at least one camera, a good share of its projection *inside that camera's image* is
covered by no other piece (``UNIQUE_SHARE``). What falls outside an image is support from
nothing: a camera that cannot see a piece cannot vouch for it, so a phantom slab kept by
``outside="keep"`` is not kept because it projects outside the images. The largest piece is
always kept, and crumbs of fewer than ``MIN_VOXELS`` voxels are dropped.

Projections are made of the pieces' surface voxel centres, binned on a coarse pixel grid
(about two voxel footprints a bin) so that the dots cover the projected area without holes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from calib.camera import Camera
from recon.grid import Grid, occupied_box
from recon.undistort import project_points

MIN_VOXELS = 27
UNIQUE_SHARE = 0.2


@dataclass(frozen=True)
class Pieces:
    """Attributes:
        occupancy: (nx, ny, nz) bool, the kept pieces only.
        sizes: voxel count of every piece of at least MIN_VOXELS voxels, largest first.
        kept: for each of those, whether it was kept.
        crumbs: voxels dropped as crumbs (pieces under MIN_VOXELS).
    """

    occupancy: np.ndarray
    sizes: list[int]
    kept: list[bool]
    crumbs: int

    @property
    def dropped_voxels(self) -> int:
        return self.crumbs + sum(s for s, k in zip(self.sizes, self.kept) if not k)


def _label(occupancy):
    """(nx, ny, nz) bool -> (labels int32 (0 = empty, 1.. = pieces by decreasing size), sizes largest first)."""
    occupancy = np.asarray(occupancy, bool)
    full = np.zeros(occupancy.shape, np.int32)
    box = occupied_box(occupancy)
    if box is None:
        return full, np.zeros(0, np.int64)
    labels, n = ndimage.label(occupancy[box], structure=np.ones((3, 3, 3), bool))  # on the occupied box only
    if n <= 1:  # one piece: nothing to sort
        full[box] = labels
        return full, np.array([int(np.count_nonzero(labels))] if n else [], np.int64)
    sizes = np.bincount(labels.ravel(), minlength=n + 1)[1:]
    order = np.argsort(-sizes, kind="stable")
    relabel = np.zeros(n + 1, np.int32)
    relabel[order + 1] = np.arange(1, n + 1)
    full[box] = relabel[labels]
    return full, sizes[order]


def surface(occupancy) -> np.ndarray:
    """(nx, ny, nz) bool -> the occupied voxels with an empty 6-neighbour (or on the grid's border)."""
    occ = np.asarray(occupancy, bool)
    inner = occ.copy()
    for a in range(3):
        lo = [slice(None)] * 3
        hi = [slice(None)] * 3
        lo[a], hi[a] = slice(0, -1), slice(1, None)
        inner[tuple(lo)] &= occ[tuple(hi)]
        inner[tuple(hi)] &= occ[tuple(lo)]
        edge = [slice(None)] * 3
        for i in (0, -1):
            edge[a] = i
            inner[tuple(edge)] = False
    return occ & ~inner


def unique_shares(labels, n: int, grid: Grid, cameras: list[Camera]) -> np.ndarray:
    """(nx, ny, nz) labels 1..n (0 empty) -> (n, C) float: per camera, the share of each piece's
    projected bins that no other piece covers."""
    occ = (labels > 0) & (labels <= n)
    idx = np.argwhere(surface(occ))
    lab = labels[tuple(idx.T)].astype(np.int64) - 1
    pts = grid.centers(idx)
    shares = np.zeros((n, len(cameras)))
    for c, cam in enumerate(cameras):
        u, v, z = project_points(cam, pts)
        with np.errstate(invalid="ignore"):  # only what the camera sees supports a piece
            ok = (z > 1e-6) & (u >= -0.5) & (u <= cam.width - 0.5) & (v >= -0.5) & (v <= cam.height - 0.5)
        px = grid.voxel_size * cam.K[0, 0] / np.median(z[ok]) if ok.any() else 1.0
        b = max(2.0, 2.0 * px)
        cols = int(np.ceil(cam.width / b)) + 2
        with np.errstate(invalid="ignore"):
            bins = (np.floor(v / b).astype(np.int64) + 1) * cols + np.floor(u / b).astype(np.int64) + 1
        keys = _unique(bins[ok] * n + lab[ok])  # each (bin, piece) once
        pair_bin, pair_lab = keys // n, keys % n
        starts = np.r_[True, pair_bin[1:] != pair_bin[:-1]]  # keys are sorted by bin
        run = np.diff(np.r_[np.flatnonzero(starts), len(keys)])
        alone = np.repeat(run == 1, run)
        total = np.bincount(pair_lab, minlength=n)
        single = np.bincount(pair_lab[alone], minlength=n)
        shares[:, c] = single / np.maximum(total, 1)
    return shares


def _unique(keys) -> np.ndarray:
    """np.unique of (N,) int64 keys, by marking a table when their range is small (no sort)."""
    if len(keys) == 0:
        return keys
    lo, hi = int(keys.min()), int(keys.max())
    if hi - lo > 8 * len(keys) + (1 << 20):
        return np.unique(keys)
    seen = np.zeros(hi - lo + 1, bool)
    seen[keys - lo] = True
    return np.flatnonzero(seen) + lo


def supported_pieces(occupancy, grid: Grid, cameras: list[Camera]) -> Pieces:
    """(nx, ny, nz) bool hull -> the pieces the silhouettes of ``cameras`` need (see the module docstring)."""
    occupancy = np.ascontiguousarray(occupancy, bool)
    labels, sizes = _label(occupancy)
    n = int(np.sum(sizes >= MIN_VOXELS)) or min(1, len(sizes))
    crumbs = int(sizes[n:].sum())
    if n <= 1:
        one = occupancy.copy() if len(sizes) <= 1 else labels == 1  # a single piece is the occupancy
        return Pieces(one, sizes[:n].tolist(), [True] * n, crumbs)
    shares = unique_shares(labels, n, grid, cameras)
    kept = shares.max(axis=1) >= UNIQUE_SHARE
    kept[0] = True
    keep_label = np.zeros(len(sizes) + 1, bool)
    keep_label[1:n + 1] = kept
    return Pieces(keep_label[labels], sizes[:n].tolist(), kept.tolist(), crumbs)
