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
from recon.grid import Grid, occupied_index
from recon.undistort import ideal_view, project_columns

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
    """Set the ``block``^3 voxels of each cell of (3, M) ``cells`` in ``occ`` (dims multiples of block)."""
    if cells.shape[1] == 0:
        return
    px, py, pz = occ.shape
    view = occ.reshape(px // block, block, py // block, block, pz // block, block)
    view[cells[0], :, cells[1], :, cells[2], :] = True


def _children(cells, pending, block, dims):
    """(3, M) cells at ``block`` and their (C, M) pending flags -> the children in the grid, and theirs."""
    children = (2 * cells[:, :, None] + _CHILD.T[:, None, :]).reshape(3, -1)
    pending = np.repeat(pending, 8, axis=1)
    if children.shape[1] == 0:
        return children, pending
    limit = -(-np.asarray(dims) // (block // 2))  # children per axis that start inside the grid
    inside = None
    for a in range(3):
        if 2 * int(cells[a].max()) + 2 > limit[a]:
            ok = children[a] < limit[a]
            inside = ok if inside is None else inside & ok
    if inside is None:
        return children, pending
    return _select(children, inside), _select(pending, inside)


def _select(a, keep):
    """(K, M) array, (M,) bool -> the (K, M') columns kept (faster than ``a[:, keep]`` in numpy)."""
    return a.take(np.flatnonzero(keep), axis=1)


def _sample_centers(cells, block, grid):
    """(3, M) cells at ``block`` -> (3, M) float32 centre of each cell's sample box, grid frame (metres).

    Per axis, cell k spans voxels lo = k block .. hi = min(lo + block - 1, n - 1) (the box is
    clipped to the grid), so its centre is at (lo + hi + 1) / 2 voxels from the origin.
    """
    out = np.empty(cells.shape, np.float32)
    for a in range(3):
        k = np.arange(int(cells[a].max()) + 1)
        q = np.minimum(2 * k * block + block, k * block + grid.dims[a])
        np.take((0.5 * grid.voxel_size * q).astype(np.float32), cells[a], out=out[a])
    return out


def _camera_order(out_rate):
    """(C,) share of tested cells each classifier carved last level -> the test order, best carvers first."""
    return np.argsort(-out_rate, kind="stable")


def _classify_leaves(projectors, grid, cells, pending, order):
    """(3, M) leaf voxels, centre sampling, (C, M) pending -> (M,) bool kept; returns tests made."""
    p = _sample_centers(cells, 1, grid)
    alive = np.ones(cells.shape[1], bool)
    tests = 0
    for c in order:
        idx = np.flatnonzero(pending[c] & alive)
        tests += len(idx)
        if len(idx):
            alive[idx[~projectors[c].classify_points(p[0].take(idx), p[1].take(idx), p[2].take(idx))]] = False
    return alive, tests


def _classify(projectors, grid, cells, pending, block, sample, order):
    """(3, M) cells, (C, M) pending -> ((M,) int8 status OUT/IN/MIXED, tests made, (C,) out rates).

    A camera that finds a cell wholly inside its silhouette is cleared from the cell's
    pending flags (its descendants are inside too); only pending cameras test a cell, in
    ``order``, and a cell carved by one camera is not tested by the later ones.
    """
    qc = _sample_centers(cells, block, grid)
    half = 0.5 * grid.voxel_size * (block - 1 if sample == "center" else block)
    alive = np.ones(cells.shape[1], bool)
    out_rate = np.zeros(len(projectors))
    tests = 0
    for c in order:
        idx = np.flatnonzero(pending[c] & alive)
        tests += len(idx)
        if len(idx) == 0:
            continue
        q = qc if len(idx) == cells.shape[1] else [qc[a].take(idx) for a in range(3)]
        s = projectors[c].classify_boxes(q[0], q[1], q[2], half)
        out = idx[s == OUT]
        alive[out] = False
        out_rate[c] = len(out) / len(idx)
        pending[c, idx[s == IN]] = False
    status = np.where(pending.any(axis=0), MIXED, IN).astype(np.int8)
    status[~alive] = OUT
    return status, tests, out_rate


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
    cells = np.indices(tuple(nb), np.int32).reshape(3, -1)
    pending = np.ones((len(projectors), cells.shape[1]), bool)
    order = np.arange(len(projectors))
    tests = 0
    while cells.shape[1]:
        if sample == "center" and block <= 2:  # point tests of the 8 children beat one box test
            if block == 2:
                cells, pending = _children(cells, pending, 2, grid.dims)
            kept, n = _classify_leaves(projectors, grid, cells, pending, order)
            _fill(occ, _select(cells, kept), 1)
            tests += n
            break
        status, n, out_rate = _classify(projectors, grid, cells, pending, block, sample, order)
        order = _camera_order(out_rate)
        tests += n
        if block == 1:
            _fill(occ, _select(cells, status != OUT), 1)  # leaves: anything not carved is kept
            break
        _fill(occ, _select(cells, status == IN), block)
        mixed = status == MIXED
        cells, pending = _children(_select(cells, mixed), _select(pending, mixed), block, grid.dims)
        block //= 2
    occ = np.ascontiguousarray(occ[: grid.dims[0], : grid.dims[1], : grid.dims[2]])
    return Hull(occ, grid, [c.name for c in cameras], tests)


def drop_unseen(hull: Hull, cameras: list[Camera], probe: int = 4000) -> int:
    """Clear, in place, the occupied voxels whose centres no camera sees (outside every image, or
    behind every camera); returns how many. With ``outside="keep"`` a camera cannot carve what lies
    outside its image, so a region that *no* camera sees survives with no evidence at all (a
    phantom slab above the images' top edges, say). A sample of ``probe`` voxels is tested first:
    when every one is seen, as in a studio whose cameras all frame the subject, that is the end.
    """
    sample = occupied_index(hull.occupancy, probe)
    if len(sample) == 0 or _seen(hull.grid.centers(sample), cameras).all():
        return 0
    idx = np.argwhere(hull.occupancy)
    unseen = ~_seen(hull.grid.centers(idx), cameras)
    hull.occupancy[tuple(idx[unseen].T)] = False
    return int(unseen.sum())


def _seen(points, cameras: list[Camera]) -> np.ndarray:
    """(N, 3) world -> (N,) bool: inside the image of at least one camera, in front of it."""
    seen = np.zeros(len(points), bool)
    for cam in cameras:
        uv, z = cam.project_with_depth(points)
        seen |= cam.in_image(uv) & (z > 1e-6)
    return seen


def outside_report(hull: Hull, cameras: list[Camera], max_points: int = 20000) -> dict[str, float]:
    """Camera name -> fraction of the hull's voxels outside its image (a sample of them)."""
    pts = hull.grid.centers(occupied_index(hull.occupancy, max_points))
    xyz = np.ascontiguousarray(pts.T)
    out = {}
    for cam in cameras:
        if len(pts) == 0:
            out[cam.name] = 0.0
            continue
        u, v, z = project_columns(cam, xyz)
        out[cam.name] = float(np.mean(~cam.in_image(np.stack([u, v], axis=1)) | (z <= 1e-6)))
    return out
