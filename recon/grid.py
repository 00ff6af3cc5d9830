"""A regular, axis-aligned voxel grid in the world frame (conventions: :mod:`calib.camera`).

Voxel ``(i, j, k)`` spans ``origin + [i, i+1] * voxel_size`` along x (and so on); its centre
is ``origin + (i + 0.5) * voxel_size``. The *lattice* of a grid is the set of half-voxel
positions ``origin + q * voxel_size / 2``, q = 0..2n: even q are voxel corners, odd q are
voxel centres (voxel i's centre is q = 2i + 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from calib.errors import InputError

MAX_VOXELS = 512**3
MIN_RESOLUTION = 2  # the coarsest R^3-equivalent grid


@dataclass(frozen=True, eq=False)
class Grid:
    """Attributes:
        origin: (3,) float, world: the minimum corner of voxel (0, 0, 0).
        voxel_size: edge of one (cubic) voxel, metres.
        dims: (nx, ny, nz) voxel counts.
    """

    origin: np.ndarray
    voxel_size: float
    dims: tuple[int, int, int]

    def __post_init__(self):
        object.__setattr__(self, "origin", np.asarray(self.origin, float).reshape(3))
        object.__setattr__(self, "dims", tuple(int(d) for d in self.dims))
        if not (self.voxel_size > 0 and min(self.dims) > 0):
            raise InputError(f"voxel grid: needs a positive voxel size and dims, got {self.voxel_size}, {self.dims}")
        if np.prod(self.dims, dtype=np.int64) > MAX_VOXELS:
            raise InputError(f"voxel grid: {self.dims} is more than {MAX_VOXELS} voxels; use a coarser resolution")

    @classmethod
    def from_box(cls, lo, hi, resolution: int | None = None, voxel_size: float | None = None) -> "Grid":
        """A grid covering the box ``lo``..``hi`` (3,) world, centred on it.

        Give either ``voxel_size`` (metres) or ``resolution``: the "R^3-equivalent" grid,
        i.e. the cubic voxel that splits the box into as many voxels as an R x R x R grid.
        """
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        ext = np.maximum(hi - lo, 1e-9)
        if voxel_size is None:
            if not resolution or resolution < MIN_RESOLUTION:
                raise InputError(f"voxel grid: resolution must be >= {MIN_RESOLUTION}, got {resolution}")
            voxel_size = float(np.cbrt(np.prod(ext) / float(resolution) ** 3))
        dims = np.maximum(1, np.ceil(ext / voxel_size - 1e-9)).astype(int)
        origin = 0.5 * (lo + hi) - 0.5 * dims * voxel_size
        return cls(origin, float(voxel_size), tuple(dims))

    @property
    def shape(self) -> tuple[int, int, int]:
        return self.dims

    @property
    def n_voxels(self) -> int:
        return int(np.prod(self.dims, dtype=np.int64))

    @property
    def lo(self) -> np.ndarray:
        """(3,) float, world: the grid's minimum corner."""
        return self.origin.copy()

    @property
    def hi(self) -> np.ndarray:
        """(3,) float, world: the grid's maximum corner."""
        return self.origin + np.asarray(self.dims) * self.voxel_size

    def lattice(self, axis: int) -> np.ndarray:
        """(2 n + 1,) float, world: half-voxel positions along ``axis``."""
        n = self.dims[axis]
        return self.origin[axis] + 0.5 * self.voxel_size * np.arange(2 * n + 1)

    def centers(self, index) -> np.ndarray:
        """(N, 3) int voxel indices -> (N, 3) float, world voxel centres."""
        return self.origin + (np.asarray(index, float).reshape(-1, 3) + 0.5) * self.voxel_size

    def index_of(self, points) -> np.ndarray:
        """(N, 3) world points -> (N, 3) int voxel indices (may lie outside the grid)."""
        return np.floor((np.asarray(points, float).reshape(-1, 3) - self.origin) / self.voxel_size).astype(int)


def occupied_box(occupancy) -> tuple[slice, slice, slice] | None:
    """(nx, ny, nz) bool -> the slices of its occupied box (None if empty)."""
    occupancy = np.asarray(occupancy, bool)
    yz = occupancy.any(axis=0)  # two passes over the grid, not three
    spans = [occupancy.reshape(len(occupancy), -1).any(axis=1), yz.any(axis=1), yz.any(axis=0)]
    out = []
    for hit in spans:
        hit = np.flatnonzero(hit)
        if len(hit) == 0:
            return None
        out.append(slice(int(hit[0]), int(hit[-1]) + 1))
    return tuple(out)


def occupied_index(occupancy, max_points: int = 0) -> np.ndarray:
    """(nx, ny, nz) bool -> (N, 3) int indices of its occupied voxels, in C order; with ``max_points``
    > 0, an even sample of at most that many (cheaper than ``np.argwhere`` then sampling)."""
    occupancy = np.asarray(occupancy, bool)
    flat = np.flatnonzero(occupancy)
    if 0 < max_points < len(flat):
        flat = flat[np.linspace(0, len(flat) - 1, max_points).astype(np.int64)]
    return np.stack(np.unravel_index(flat, occupancy.shape), axis=1)
