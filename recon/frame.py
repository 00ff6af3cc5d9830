"""One frame of the multi-camera pipeline: masks -> bounds -> carved hull -> the pieces the
silhouettes need (:mod:`recon.components`) -> mesh -> g, h (:func:`recon.subject.contact_root`).

Bad input stops with a one-line :class:`InputError`: an empty mask names its camera; a
hull that comes out empty (or frusta that do not meet) names the camera that disagrees
most (:mod:`recon.diagnose`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from calib.camera import Camera
from calib.errors import InputError
from calib.plane import Plane
from recon.bounds import frustum_bounds
from recon.carve import Hull, carve, drop_unseen
from recon.components import Pieces, supported_pieces
from recon.diagnose import worst_camera
from recon.grid import Grid
from recon.mesh import Mesh, hull_mesh
from recon.pointtest import HullTest
from recon.resolution import footprint
from recon.subject import CONTACT_TOL, contact_point
from recon.surface import SilhouetteDistance


@dataclass(frozen=True)
class HullOptions:
    """Attributes:
        resolution: R for an R^3-equivalent grid over the bounds (ignored if voxel_size > 0).
        voxel_size: metres; 0 to use ``resolution``.
        outside: "keep" or "carve" voxels outside a camera's image.
        sample: "center" or "corners" (see :mod:`recon.carve`).
        smooth: Taubin iterations.
        budget: triangle budget (0: no decimation).
        subvoxel: place the surface inside the boundary voxels by the silhouettes' signed
            distances (:mod:`recon.surface`) instead of halfway between voxel centres.
    """

    resolution: int = 128
    voxel_size: float = 0.0
    outside: str = "keep"
    sample: str = "center"
    smooth: int = 10
    budget: int = 0
    subvoxel: bool = True


@dataclass(eq=False)
class FrameHull:
    """Attributes:
        hull: the carved voxels.
        mesh: the cleaned mesh (world).
        g: (3,) world floor contact point; h: height in metres.
        pieces: the hull's connected pieces and which were kept (:mod:`recon.components`).
        ms: stage -> milliseconds (bounds, carve, mesh).
    """

    hull: Hull
    mesh: Mesh
    g: np.ndarray
    h: float
    pieces: Pieces | None = None
    ms: dict[str, float] = field(default_factory=dict)


def check_masks(cameras: list[Camera], masks, where: str = "") -> None:
    """One-line InputError for a mask that is empty or the wrong size."""
    for cam, m in zip(cameras, masks):
        if np.shape(m) != (cam.height, cam.width):
            raise InputError(f"{where}camera {cam.name!r}: mask is {np.shape(m)[1::-1]}, calibration says {cam.image_size}")
        if not np.any(m):
            raise InputError(f"{where}camera {cam.name!r}: the mask is empty (the subject is not in view); "
                             "leave the camera out or fix its mask")


def carve_frame(cameras: list[Camera], masks, options: HullOptions, floor: Plane | None = None,
                where: str = "") -> tuple[Hull, dict[str, float]]:
    """Masks -> hull on a grid fitted to the frusta's intersection; raises with a diagnosis if empty."""
    check_masks(cameras, masks, where)
    t0 = time.perf_counter()
    try:
        lo, hi = frustum_bounds(cameras, masks, floor)
    except InputError as e:
        raise InputError(f"{where}{e}; {worst_camera(cameras, masks, options.outside)}") from None
    grid = Grid.from_box(lo, hi, options.resolution, options.voxel_size or None)
    t1 = time.perf_counter()
    hull = carve(cameras, masks, grid, options.outside, options.sample, floor)
    t2 = time.perf_counter()
    if hull.n_voxels == 0:
        raise InputError(f"{where}the visual hull is empty (the cameras' silhouettes share no volume: "
                         f"inconsistent calibration or masks?); {worst_camera(cameras, masks, options.outside)}")
    return hull, {"bounds": 1e3 * (t1 - t0), "carve": 1e3 * (t2 - t1)}


def _bottom_voxels(occupancy, grid: Grid, floor: Plane) -> np.ndarray:
    """(N, 3) world centres of the occupied voxels within a few voxels and the contact slab of the lowest.

    When the floor is a plane of the grid (its normal along a grid axis, as in the pipeline's internal
    world), only the lowest layers along that axis are read, not the whole grid.
    """
    occ = np.asarray(occupancy, bool)
    thick = CONTACT_TOL + 3 * grid.voxel_size
    axis = int(np.argmax(np.abs(floor.normal)))
    offset = [0, 0, 0]
    if abs(floor.normal[axis]) > 1 - 1e-9:
        layers = np.flatnonzero(occ.any(axis=tuple(a for a in range(3) if a != axis)))
        if len(layers) == 0:
            raise InputError("subject: the hull is empty")
        span = int(np.ceil(thick / grid.voxel_size)) + 1
        lo, hi = (layers[0], layers[0] + span) if floor.normal[axis] > 0 else (layers[-1] + 1 - span, layers[-1] + 1)
        lo = max(int(lo), 0)
        take = [slice(None)] * 3
        take[axis] = slice(lo, int(hi))
        occ, offset[axis] = occ[tuple(take)], lo
    pts = grid.centers(np.argwhere(occ) + np.array(offset))
    d = floor.signed_distance(pts)
    return pts[d <= d.min() + thick]


def hull_root(cameras: list[Camera], masks, floor: Plane, pieces: Pieces, grid: Grid, mesh: Mesh,
              outside: str = "keep") -> tuple[np.ndarray, float]:
    """g (3,) world (the contact slab, measured with the continuous hull test) and h (the mesh's top).

    The slab is the truth's ``CONTACT_TOL`` thick, or as thick as the hull's resolution there (a voxel,
    or the cameras' median pixel footprint at the feet) when that is coarser: below it the hull cannot
    tell which foot is lower.
    """
    test = HullTest(cameras, masks, outside == "keep", floor, pieces.occupancy, grid)
    bottom = _bottom_voxels(pieces.occupancy, grid, floor)
    pixel = float(np.median([footprint(c, bottom.mean(axis=0)) for c in cameras]))
    band = max(CONTACT_TOL, grid.voxel_size, pixel)
    g = contact_point(bottom, floor, test, grid.voxel_size, band)
    return g, float(floor.signed_distance(mesh.vertices).max())


def reconstruct_frame(cameras: list[Camera], masks, floor: Plane, options: HullOptions = HullOptions(),
                      where: str = "") -> FrameHull:
    """Carve, keep the pieces the silhouettes need, mesh and measure one frame (``floor`` known or estimated)."""
    hull, ms = carve_frame(cameras, masks, options, floor, where)
    t0 = time.perf_counter()
    if options.outside == "keep":
        drop_unseen(hull, cameras)
        if hull.n_voxels == 0:
            raise InputError(f"{where}no camera sees any part of the visual hull")
    pieces = supported_pieces(hull.occupancy, hull.grid, cameras)
    t1 = time.perf_counter()
    distance = SilhouetteDistance(cameras, masks, options.outside == "keep") if options.subvoxel else None
    mesh = hull_mesh(pieces.occupancy, hull.grid, options.smooth, options.budget, largest_only=False,
                     distance=distance)
    t2 = time.perf_counter()
    g, h = hull_root(cameras, masks, floor, pieces, hull.grid, mesh, options.outside)
    ms.update(pieces=1e3 * (t1 - t0), mesh=1e3 * (t2 - t1), subject=1e3 * (time.perf_counter() - t2))
    return FrameHull(hull, mesh, g, h, pieces, ms)
