"""The subject's floor contact point g and height h, and the floor when calib.json has none.

Definitions (world frame, up = the floor's normal), shared by the synthetic truth
(:func:`mesh_root` of the posed mesh, :mod:`studio.synth.sequence`) and the hull:

- h: the extent along up above the floor, ``max(up . v) - floor offset``;
- g: the centroid of the subject's *footprint* in the contact band: the part of the body
  within ``CONTACT_TOL`` (5 cm) of its lowest point, seen from straight above, weighted by
  area and put on the floor.

Why a footprint and a 5 cm band: the "lowest point" of a pair of feet is ill-posed. Any
sole vertex may be lowest by a millimetre, so a thin slab jumps between the feet from
frame to frame, and a vertex mean weighs a foot by its tessellation (the low-poly
RobotExpressive has 3-4 vertices at a toe). A visual hull cannot tell a foot on the floor
from one lifted a few centimetres either: the cameras look down, so the hull fills the
wedge under a raised foot down to the floor. Within a 5 cm band both feet of a double
stance count, each by the floor area it covers, which the hull measures about as well
as the mesh does.

:func:`contact_point` is the hull's g: the same band above the hull's lowest point, measured
on the hull itself with the continuous point test of :mod:`recon.pointtest` (finer than the
voxels), as the floor area of the sample columns that hold a hull point in the band.
:func:`subject_root` is the fallback for a bare point set: the mean of its points in the band.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from calib.camera import Camera
from calib.errors import InputError
from calib.plane import Plane
from recon.raster import rasterize_triangles

CONTACT_TOL = 0.05  # metres above the lowest point that count as the contact band
FOOTPRINT_CELL = 0.002  # metres: the floor raster of a mesh's footprint


def subject_root(vertices, floor: Plane, tol: float = CONTACT_TOL) -> tuple[np.ndarray, float]:
    """(V, 3) world points -> (g (3,) world on the floor: the mean of the points in the contact band, h metres)."""
    v = np.asarray(vertices, float).reshape(-1, 3)
    if len(v) == 0:
        raise InputError("subject: the hull has no vertices")
    height = floor.signed_distance(v)
    contact = v[height <= height.min() + tol]
    g = floor.project_points(contact.mean(axis=0, keepdims=True))[0]
    return g, float(height.max())


def mesh_root(vertices, faces, floor: Plane, band: float = CONTACT_TOL,
              cell: float = FOOTPRINT_CELL) -> tuple[np.ndarray, float]:
    """(V, 3) world vertices and (F, 3) int faces of a mesh -> (g (3,) world on the floor, h metres).

    g is the area centroid of the footprint of the mesh's part within ``band`` of its lowest point
    (the module docstring): the triangles are clipped at that height, seen from above and filled
    on a floor raster of ``cell`` metres.
    """
    from trimesh.intersections import slice_faces_plane

    v = np.asarray(vertices, float).reshape(-1, 3)
    f = np.asarray(faces, np.int64).reshape(-1, 3)
    if len(v) == 0 or len(f) == 0:
        raise InputError("subject: the mesh has no triangles")
    height = floor.signed_distance(v)
    top = floor.project_points(v[:1])[0] + (height.min() + band) * floor.normal
    near = f[(height[f] <= height.min() + band).any(axis=1)]  # only these can reach into the band
    low_v, low_f = slice_faces_plane(v, near, -floor.normal, top)[:2]
    if len(low_f) == 0:
        return subject_root(v, floor, band)
    axes = floor_axes(floor.normal)
    tri = (low_v @ axes.T)[low_f]                                  # (T, 3, 2) floor coordinates
    lo = tri.reshape(-1, 2).min(axis=0) - 2 * cell
    size = np.ceil((tri.reshape(-1, 2).max(axis=0) - lo) / cell).astype(int) + 3
    # the exact rasteriser: a closed mesh's top and bottom overlap from above, and must not cancel
    rows, cols = np.nonzero(rasterize_triangles((tri - lo) / cell, (int(size[0]), int(size[1]))))
    if len(rows) == 0:
        return subject_root(v, floor, band)
    uv = lo + np.array([cols.mean(), rows.mean()]) * cell
    g = floor.project_points((uv[0] * axes[0] + uv[1] * axes[1])[None])[0]
    return g, float(height.max())


def floor_axes(normal) -> np.ndarray:
    """(3,) unit floor normal -> (2, 3) two unit axes spanning the floor plane."""
    n = np.asarray(normal, float)
    a = np.eye(3)[int(np.argmin(np.abs(n)))]
    e1 = np.cross(n, a)
    e1 /= np.linalg.norm(e1)
    return np.array([e1, np.cross(n, e1)])


def slab_samples(points, floor: Plane, base: float, band: float, cell: float, per_cell: int = 2) -> np.ndarray:
    """(C, K, 3) world: C columns of K samples filling the slab ``base``..``base + band`` above the
    floor, under the (N, 3) world ``points`` in or near the slab.

    The floor is split into square cells of side ``cell``; the cells that hold a nearby point, and
    their 8 neighbours, get ``per_cell`` x ``per_cell`` columns, spaced ``cell / per_cell`` along the
    floor and about as much up the slab (the same K heights in every column).
    """
    v = np.asarray(points, float).reshape(-1, 3)
    near = v[floor.signed_distance(v) <= base + band + cell]
    axes = floor_axes(floor.normal)
    cells = np.floor(near @ axes.T / cell).astype(np.int64)
    ring = np.array([(i, j) for i in (-1, 0, 1) for j in (-1, 0, 1)])
    cells = (cells[:, None, :] + ring[None]).reshape(-1, 2)
    if len(cells):  # np.unique(cells, axis=0), on one int64 key per cell (the same rows, in the same order)
        lo = cells.min(axis=0)
        span = int(cells[:, 1].max() - lo[1]) + 1
        key = np.unique((cells[:, 0] - lo[0]) * span + (cells[:, 1] - lo[1]))
        cells = np.stack([key // span + lo[0], key % span + lo[1]], axis=1)
    step = cell / per_cell
    sub = (np.array([(i, j) for i in range(per_cell) for j in range(per_cell)]) + 0.5) * step
    uv = (cells[:, None, :] * cell + sub[None]).reshape(-1, 2)
    k = max(2, int(np.ceil(band / step)))
    heights = floor.offset + base + (np.arange(k) + 0.5) * band / k
    cols = uv[:, 0, None] * axes[0] + uv[:, 1, None] * axes[1]
    return cols[:, None, :] + heights[None, :, None] * floor.normal


def contact_point(points, floor: Plane, inside, cell: float, band: float = CONTACT_TOL) -> np.ndarray:
    """g (3,) world on the floor: the centroid of the hull's footprint in the contact band (module docstring).

    Args:
        points: (N, 3) world, dense samples of the hull (its voxel centres), at least near its bottom.
        inside: callable (N, 3) world -> (N,) bool, e.g. :class:`recon.pointtest.HullTest`.
        cell: the sampling cell in metres (the voxel size: columns are half a cell apart, and the
            lowest of ``points`` is taken to be within a cell of the hull's lowest point).
        band: the contact band's thickness (``CONTACT_TOL``, or more where the hull is coarser).

    Falls back to :func:`subject_root` of ``points`` when the slab holds no hull point.
    """
    p = np.asarray(points, float).reshape(-1, 3)
    if len(p) == 0:
        raise InputError("subject: the hull is empty")
    lo = max(0.0, float(floor.signed_distance(p).min()) - cell)
    cols = slab_samples(p, floor, lo, band + 2 * cell, cell)        # (C, K, 3)
    hit = inside(cols.reshape(-1, 3)).reshape(cols.shape[:2])
    if not hit.any():
        return subject_root(p, floor, band)[0]
    height = floor.signed_distance(cols[0])                          # (K,), the same in every column
    in_band = hit & (height <= height[hit.any(axis=0)].min() + band)[None]
    foot = cols[in_band.any(axis=1), 0]                              # one point per footprint column
    return floor.project_points(foot.mean(axis=0, keepdims=True))[0]


def ring_up(cameras: list[Camera], hint=(0.0, 0.0, 1.0)) -> tuple[np.ndarray, str]:
    """The up direction from the camera ring: ((3,) unit, how it was found).

    Studio cameras are mounted level (no roll), so their x axes are horizontal and up is
    the direction perpendicular to all of them (least squares), turned to agree with the
    cameras' image up (-y axes). If the cameras are rolled by more than ~5 deg on average,
    the normal of the ring's plane is used when the centres are planar; otherwise the
    mean image up. ``hint`` (the calib's world up) only breaks ties.
    """
    image_up = -np.mean([c.R[1] for c in cameras], axis=0)
    if np.linalg.norm(image_up) < 1e-6:
        image_up = np.asarray(hint, float)
    image_up = image_up / np.linalg.norm(image_up)
    if len(cameras) >= 2:
        _, s, vt = np.linalg.svd(np.array([c.R[0] for c in cameras]))
        if s[1] > 0.3 and s[2] / np.sqrt(len(cameras)) < np.sin(np.radians(5)):
            up = vt[2] if vt[2] @ image_up >= 0 else -vt[2]
            return up, "direction perpendicular to the (level) cameras' x axes"
    if len(cameras) >= 3:
        centers = np.array([c.center for c in cameras])
        _, s, vt = np.linalg.svd(centers - centers.mean(0))
        if s[1] > 1e-6 and s[2] < 0.2 * s[1]:
            up = vt[2] if vt[2] @ image_up >= 0 else -vt[2]
            return up, "normal of the camera ring's plane"
    return image_up, "mean image-up direction of the cameras"


@dataclass(frozen=True)
class FloorEstimate:
    """Attributes:
        plane: the estimated floor.
        how: a one-line description of how it was found, for the report.
        n_frames: frames that contributed.
    """

    plane: Plane
    how: str
    n_frames: int


def estimate_floor(lowest_points, cameras: list[Camera], up_hint=(0.0, 0.0, 1.0)) -> FloorEstimate:
    """Floor from each frame's lowest hull point (F, 3) world and the camera ring's up.

    The floor's normal is the ring's up; it passes at the 10th percentile of the lowest
    points' heights (robust to a frame whose hull bottom is cut short).
    """
    pts = np.asarray(lowest_points, float).reshape(-1, 3)
    if len(pts) == 0:
        raise InputError("floor estimate: no frame gave a hull")
    up, how = ring_up(cameras, up_hint)
    hint = np.asarray(up_hint, float) / np.linalg.norm(up_hint)
    angle = float(np.degrees(np.arccos(np.clip(up @ hint, -1, 1))))
    offset = float(np.percentile(pts @ up, 10))
    text = (f"floor estimated: normal ({up[0]:.3f}, {up[1]:.3f}, {up[2]:.3f}) from the {how} "
            f"({angle:.1f} deg from calib's world up), offset {offset:.3f} m from the lowest hull points "
            f"of {len(pts)} frame(s)")
    return FloorEstimate(Plane(up, offset), text, len(pts))


def lowest_point(points, up) -> np.ndarray:
    """(N, 3) world points -> (3,) the lowest along ``up``."""
    p = np.asarray(points, float).reshape(-1, 3)
    return p[int(np.argmin(p @ np.asarray(up, float)))]
