"""Coarse-to-fine visual hull carving.

The grid is covered by cubic cells of 2^L voxels per side (about 8 per axis at the
top). Each level classifies every live cell against every camera in bulk
(:class:`recon.cellproject.CellProjector`): a cell outside any silhouette is carved,
a cell inside all of them is filled whole, and only cells straddling a silhouette
border are split into 8 children. The work grows with the hull's surface, not with
its volume.

Sampling rule (``sample``):

- ``"center"`` (default): a voxel is occupied when its centre projects onto a mask
  pixel (nearest pixel) in every camera: the usual, unbiased visual hull.
- ``"corners"``: a voxel is kept when its projected box touches the bilinear support of
  the mask (a pixel, or a point less than a pixel from one) in every camera: a
  conservative hull that contains the subject, the rule of open3d's
  ``VoxelGrid.carve_silhouette`` (a voxel stays when a corner's bilinear mask value is > 0).

Distorted cameras are turned into ideal pinhole cameras once, by remapping their masks
(:func:`recon.undistort.ideal_view`).

Voxels that project outside a camera's image (or behind it) are kept by that camera
(``outside="keep"``, the default: it cannot tell) or carved (``"carve"``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from calib.camera import Camera
from calib.errors import InputError
from calib.plane import Plane
from recon.cellproject import IN, MIXED, OUT, CellProjector, FloorClassifier
from recon.grid import Grid
from recon.undistort import ideal_view

OUTSIDE_POLICIES = ("keep", "carve")
SAMPLES = ("center", "corners")
_CHILD = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], np.int32)


@dataclass(eq=False)
class Hull:
    """A carved visual hull.

    Attributes:
        occupancy: (nx, ny, nz) bool, indexed like ``grid``.
        grid: the voxel grid.
        cameras: names of the cameras that carved it.
        cells_tested: cell-camera tests made (a measure of the work).
    """

    occupancy: np.ndarray
    grid: Grid
    cameras: list[str]
    cells_tested: int = 0

    @property
    def n_voxels(self) -> int:
        return int(self.occupancy.sum())

    @property
    def volume(self) -> float:
        """Occupied volume in cubic metres."""
        return self.n_voxels * self.grid.voxel_size ** 3

    def points(self) -> np.ndarray:
        """(N, 3) float, world: centres of the occupied voxels."""
        return self.grid.centers(np.argwhere(self.occupancy))


def _fill(occ, cells, block: int) -> None:
    """Set the ``block``^3 voxels of each (M, 3) cell in ``occ`` (dims multiples of block)."""
    if len(cells) == 0:
        return
    px, py, pz = occ.shape
    view = occ.reshape(px // block, block, py // block, block, pz // block, block)
    view[cells[:, 0], :, cells[:, 1], :, cells[:, 2], :] = True


def _children(cells, pending, block, dims):
    """(M, 3) cells at ``block`` and their (M, C) pending flags -> the children in the grid, and theirs."""
    children = (2 * cells[:, None, :] + _CHILD[None]).reshape(-1, 3)
    inside = np.all(children * (block // 2) < np.asarray(dims), axis=1)
    return children[inside], np.repeat(pending, 8, axis=0)[inside]


def _sample_centers(cells, block, dims, sample):
    """(M, 3) cells at ``block`` -> (M, 3) lattice index of each cell's sample-box centre."""
    lo = cells * block
    hi = np.minimum(lo + block - 1, np.asarray(dims) - 1)
    return lo + hi + 1  # (2 lo + 1 + 2 hi + 1) / 2 for centres, (2 lo + 2 hi + 2) / 2 for corners


def _classify_leaves(projectors, grid, cells, pending):
    """(M, 3) leaf voxels, centre sampling, (M, C) pending -> (M,) bool kept; returns tests made."""
    q = 2 * cells + 1
    alive = np.ones(len(cells), bool)
    tests = 0
    for c, p in enumerate(projectors):
        idx = np.flatnonzero(pending[:, c] & alive)
        tests += len(idx)
        if len(idx):
            alive[idx[~p.classify_points(q[idx, 0], q[idx, 1], q[idx, 2])]] = False
    return alive, tests


def _classify(projectors, grid, cells, pending, block, sample):
    """(M, 3) cells, (M, C) pending -> ((M,) int8 status OUT/IN/MIXED, tests made).

    A camera that finds a cell wholly inside its silhouette is cleared from the cell's
    pending flags (its descendants are inside too); only pending cameras test a cell.
    """
    qc = _sample_centers(cells, block, grid.dims, sample)
    half = 0.5 * grid.voxel_size * (block - 1 if sample == "center" else block)
    alive = np.ones(len(cells), bool)
    tests = 0
    for c, p in enumerate(projectors):
        idx = np.flatnonzero(pending[:, c] & alive)
        tests += len(idx)
        if len(idx) == 0:
            continue
        s = p.classify_boxes(qc[idx], half)
        alive[idx[s == OUT]] = False
        pending[idx[s == IN], c] = False
    status = np.where(pending.any(axis=1), MIXED, IN).astype(np.int8)
    status[~alive] = OUT
    return status, tests


def carve(cameras: list[Camera], masks, grid: Grid, outside: str = "keep", sample: str = "center",
          floor: Plane | None = None) -> Hull:
    """Carve the visual hull of ``masks`` in ``grid``.

    Args:
        cameras: the cameras, one per mask.
        masks: list of (H, W) bool (subject = True), each its camera's image size.
        grid: the voxel grid to carve.
        outside: "keep" or "carve" voxels that project outside a camera's image.
        sample: "center" or "corners" (see the module docstring).
        floor: if given, voxels whose samples lie below it are carved too.
    """
    if outside not in OUTSIDE_POLICIES or sample not in SAMPLES:
        raise InputError(f"carve: outside must be one of {OUTSIDE_POLICIES} and sample one of {SAMPLES}")
    if len(cameras) != len(masks) or not cameras:
        raise InputError(f"carve: {len(cameras)} cameras but {len(masks)} masks")
    for cam, m in zip(cameras, masks):
        if np.shape(m) != (cam.height, cam.width):
            raise InputError(f"camera {cam.name!r}: mask is {np.shape(m)[::-1]} but the camera is {cam.image_size}")
    keep = outside == "keep"
    support = "bilinear" if sample == "corners" else "nearest"
    projectors = [CellProjector(*ideal_view(c, m, keep), grid, keep, support) for c, m in zip(cameras, masks)]
    if floor is not None:
        projectors.append(FloorClassifier(floor, grid))
    levels = max(0, int(np.ceil(np.log2(max(grid.dims) / 8.0))))
    block = 2 ** levels
    nb = -(-np.asarray(grid.dims) // block)
    occ = np.zeros(tuple(nb * block), bool)
    cells = np.argwhere(np.ones(tuple(nb), bool)).astype(np.int32)
    pending = np.ones((len(cells), len(projectors)), bool)
    tests = 0
    while len(cells):
        if sample == "center" and block <= 2:  # point tests of the 8 children beat one box test
            if block == 2:
                cells, pending = _children(cells, pending, 2, grid.dims)
            keep, n = _classify_leaves(projectors, grid, cells, pending)
            _fill(occ, cells[keep], 1)
            tests += n
            break
        status, n = _classify(projectors, grid, cells, pending, block, sample)
        tests += n
        if block == 1:
            _fill(occ, cells[status != OUT], 1)  # leaves: anything not carved is kept
            break
        _fill(occ, cells[status == IN], block)
        mixed = status == MIXED
        cells, pending = _children(cells[mixed], pending[mixed], block, grid.dims)
        block //= 2
    occ = np.ascontiguousarray(occ[: grid.dims[0], : grid.dims[1], : grid.dims[2]])
    return Hull(occ, grid, [c.name for c in cameras], tests)


def outside_report(hull: Hull, cameras: list[Camera], max_points: int = 20000) -> dict[str, float]:
    """Camera name -> fraction of the hull's voxels outside its image (a sample of them)."""
    idx = np.argwhere(hull.occupancy)
    if len(idx) > max_points:
        idx = idx[np.linspace(0, len(idx) - 1, max_points).astype(int)]
    pts = hull.grid.centers(idx)
    out = {}
    for cam in cameras:
        if len(pts) == 0:
            out[cam.name] = 0.0
            continue
        uv, z = cam.project_with_depth(pts)
        out[cam.name] = float(np.mean(~cam.in_image(uv) | (z <= 1e-6)))
    return out
