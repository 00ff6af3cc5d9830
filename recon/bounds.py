"""The bounding volume of a visual hull: the intersection of the silhouettes' frusta.

Each camera's mask gives a pyramid: the rays through the mask's bounding box in ideal
(undistorted) image coordinates. The subject lies in the intersection of all pyramids
(and above the floor, when known); its axis-aligned bounding box comes from six small
linear programs. A side of a mask box that touches the image border bounds nothing
(the subject may continue outside the frame), so that side is dropped.
"""

from __future__ import annotations

from functools import lru_cache
from itertools import combinations

import numpy as np

from calib.camera import Camera
from calib.errors import InputError
from calib.plane import Plane


def mask_box(camera: Camera, mask) -> tuple[np.ndarray, np.ndarray]:
    """(H, W) bool mask -> (4,) ideal normalised box (xmin, xmax, ymin, ymax), (4,) bool open sides.

    The box is grown by one pixel; a side is "open" when the mask touches that image border.
    """
    import cv2

    m = np.asarray(mask, bool)
    if not m.any():
        raise InputError(f"camera {camera.name!r}: the mask is empty (the subject is not in view)")
    contours, _ = cv2.findContours(m.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    px = np.concatenate([c.reshape(-1, 2) for c in contours]).astype(float)
    grow = np.array([[-1, -1], [1, -1], [-1, 1], [1, 1]], float)
    px = (px[:, None, :] + grow[None]).reshape(-1, 2)
    xy = camera.undistort_points(px)
    box = np.array([xy[:, 0].min(), xy[:, 0].max(), xy[:, 1].min(), xy[:, 1].max()])
    rows, cols = np.any(m, axis=1), np.any(m, axis=0)
    open_ = np.array([cols[0], cols[-1], rows[0], rows[-1]])
    return box, open_


def frustum_halfspaces(camera: Camera, box, open_sides, near: float = 0.05):
    """The pyramid of ``box`` as half-spaces ``A x <= b``: ((K, 3) float, (K,) float), world."""
    R, t = camera.R, camera.t
    rows = [(-R[2], t[2] - near)]  # z_cam >= near
    xmin, xmax, ymin, ymax = box
    # x_cam <= xmax z_cam  ->  (R0 - xmax R2) . X <= -(t0 - xmax t2), and so on
    for k, (axis, val, sign) in enumerate([(0, xmin, -1), (0, xmax, 1), (1, ymin, -1), (1, ymax, 1)]):
        if open_sides[k]:
            continue
        a = sign * (R[axis] - val * R[2])
        rows.append((a, -sign * (t[axis] - val * t[2])))
    return np.array([r[0] for r in rows]), np.array([r[1] for r in rows])


def frustum_bounds(cameras: list[Camera], masks, floor: Plane | None = None, pad: float = 0.02,
                   limit: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The axis-aligned box of the frusta's intersection: ((3,) lo, (3,) hi), world, grown by ``pad`` m.

    ``limit`` caps the box to that distance around the cameras' centroid where the frusta
    leave it unbounded (default: 3x the cameras' spread). Raises :class:`InputError`
    when the frusta do not meet.
    """
    A, b = [], []
    for cam, m in zip(cameras, masks):
        ai, bi = frustum_halfspaces(cam, *mask_box(cam, m))
        A.append(ai)
        b.append(bi)
    if floor is not None:
        A.append(-floor.normal[None])
        b.append(np.array([-floor.offset + pad]))
    A, b = np.concatenate(A), np.concatenate(b)
    centers = np.array([c.center for c in cameras])
    mid = centers.mean(0)
    spread = max(float(np.ptp(centers, axis=0).max()), 1.0)
    limit = 3 * spread if limit is None else limit
    if len(A) + 6 <= MAX_ENUMERATED:
        lo, hi = _box_by_vertices(A, b, mid - limit, mid + limit)
    else:
        lo, hi = _box_by_linprog(A, b, mid - limit, mid + limit)
    return lo - pad, hi + pad


MAX_ENUMERATED = 64  # up to this many half-spaces, the box comes from the polytope's vertices


def _no_intersection() -> InputError:
    return InputError("the cameras' silhouette frusta do not intersect: the calibration and the "
                      "masks disagree (no point is seen inside every mask)")


def _box_by_vertices(A, b, lo, hi, chunk: int = 20000) -> tuple[np.ndarray, np.ndarray]:
    """The axis-aligned box of ``{x : A x <= b, lo <= x <= hi}`` from its vertices: every three
    half-spaces whose planes meet in one point give a candidate, kept when it satisfies all of them.

    The same box as six linear programs (the optimum of a linear objective over a bounded polytope is
    attained at a vertex), without an LP solver: a few milliseconds for the ~40 half-spaces of 8 cameras.
    """
    A = np.concatenate([A, np.eye(3), -np.eye(3)])
    b = np.concatenate([b, hi, -lo])
    norm = np.linalg.norm(A, axis=1)
    A, b = A / norm[:, None], b / norm  # unit normals: b is a distance, the tolerance in metres
    tol = 1e-9 * max(1.0, float(np.abs(b).max()))
    i, j, k = _triples(len(A))
    best_lo, best_hi = np.full(3, np.inf), np.full(3, -np.inf)
    for s in range(0, len(i), chunk):
        a0, a1, a2 = A[i[s:s + chunk]], A[j[s:s + chunk]], A[k[s:s + chunk]]
        c12, c20, c01 = np.cross(a1, a2), np.cross(a2, a0), np.cross(a0, a1)
        det = np.einsum("ij,ij->i", a0, c12)
        ok = np.abs(det) > 1e-9
        if not ok.any():
            continue
        x = (b[i[s:s + chunk], None] * c12 + b[j[s:s + chunk], None] * c20 + b[k[s:s + chunk], None] * c01)[ok]
        x /= det[ok, None]
        x = x[np.all(x @ A.T <= b + tol, axis=1)]
        if len(x):
            best_lo = np.minimum(best_lo, x.min(axis=0))
            best_hi = np.maximum(best_hi, x.max(axis=0))
    if not np.all(np.isfinite(best_lo)):
        raise _no_intersection()
    return best_lo, best_hi


@lru_cache(maxsize=8)
def _triples(n: int):
    """All index triples i < j < k below ``n``: three (T,) int arrays."""
    t = np.array(list(combinations(range(n), 3)), np.int64).reshape(-1, 3)
    return t[:, 0], t[:, 1], t[:, 2]


def _box_by_linprog(A, b, lo, hi) -> tuple[np.ndarray, np.ndarray]:
    """The same box by six linear programs (scipy's HiGHS), for many half-spaces."""
    from scipy.optimize import linprog

    var_bounds = list(zip(lo, hi))
    out_lo, out_hi = np.zeros(3), np.zeros(3)
    for axis in range(3):
        for sign, out in ((1, out_lo), (-1, out_hi)):
            c = np.zeros(3)
            c[axis] = sign
            res = linprog(c, A_ub=A, b_ub=b, bounds=var_bounds, method="highs")
            if res.status != 0:
                raise _no_intersection()
            out[axis] = res.x[axis]
    return out_lo, out_hi
