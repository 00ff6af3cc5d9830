"""Exact silhouette rasterisation of a triangle mesh in any camera.

A pixel is covered when its centre lies inside (or on the edge of) a projected
triangle. Every triangle is cut into the pixel rows it spans; each (triangle, row)
pair gives one span of covered columns, and the spans are accumulated as +1/-1 marks
and a cumulative sum per row. Overlaps add up instead of cancelling (the trap of a
single ``cv2.fillPoly`` call), and the cost grows with rows, not pixels. The span loop
is compiled with numba (:func:`_span_marks`); its first call in a process compiles it
(a few seconds, then cached on disk).
"""

from __future__ import annotations

import numpy as np

from calib.camera import Camera

_EPS = 1e-9


def rasterize_triangles(tris, image_size) -> np.ndarray:
    """(F, 3, 2) pixel triangles -> (H, W) bool coverage at pixel centres."""
    tris = np.asarray(tris, np.float64).reshape(-1, 3, 2)
    faces = np.arange(3 * len(tris), dtype=np.int64).reshape(-1, 3)
    return _coverage(tris.reshape(-1, 2), np.ones(3 * len(tris)), faces, 0.0, image_size)


def _coverage(uv, z, faces, near: float, image_size) -> np.ndarray:
    """(V, 2) pixels, (V,) depths, (F, 3) faces -> (H, W) bool; faces with a depth <= ``near`` are skipped."""
    w, h = image_size
    acc = np.zeros((h, w + 1), np.int32)
    _span_marks()(np.ascontiguousarray(uv, np.float64), np.ascontiguousarray(z, np.float64),
                  np.ascontiguousarray(faces, np.int64), float(near), acc)
    return np.cumsum(acc, axis=1)[:, :w] > 0


_KERNEL = None


def _span_marks():
    """The compiled span kernel (numba is imported, and the kernel compiled, on first use)."""
    global _KERNEL
    if _KERNEL is None:
        import numba

        _KERNEL = numba.njit(cache=True, nogil=True)(_span_marks_py)
    return _KERNEL


def _span_marks_py(uv, z, faces, near, acc):
    """Mark every (triangle, row) span of covered columns: +1 at its start, -1 after its end.

    ``uv``: (V, 2) float64 pixels; ``z``: (V,) depths; ``faces``: (F, 3) int64 (faces with a depth
    <= ``near`` are skipped); ``acc``: (H, W + 1) int32 marks, added to. A pixel centre is covered
    when it is inside or on the triangle's edge (within ``_EPS``).
    """
    h, w1 = acc.shape
    w = w1 - 1
    tri = np.empty((3, 2))
    for t in range(faces.shape[0]):
        a, b, c = faces[t, 0], faces[t, 1], faces[t, 2]
        if not (z[a] > near and z[b] > near and z[c] > near):
            continue
        for k in range(3):
            tri[k, 0], tri[k, 1] = uv[faces[t, k], 0], uv[faces[t, k], 1]
        x0, y0, x1, y1, x2, y2 = tri[0, 0], tri[0, 1], tri[1, 0], tri[1, 1], tri[2, 0], tri[2, 1]
        area = (x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0)
        if not abs(area) > 1e-12:  # degenerate, or NaN vertices
            continue
        if max(x0, x1, x2) < -_EPS or min(x0, x1, x2) > w - 1 + _EPS:
            continue
        r0 = max(int(np.ceil(min(y0, y1, y2) - _EPS)), 0)
        r1 = min(int(np.floor(max(y0, y1, y2) + _EPS)), h - 1)
        for row in range(r0, r1 + 1):
            r = float(row)
            lo, hi = np.inf, -np.inf
            for e in range(3):
                px, py = tri[e, 0], tri[e, 1]
                qx, qy = tri[(e + 1) % 3, 0], tri[(e + 1) % 3, 1]
                dy = qy - py
                if (r - py) * (r - qy) <= _EPS and abs(dy) > 1e-12:
                    xi = px + (r - py) * (qx - px) / dy
                    lo, hi = min(lo, xi), max(hi, xi)
                if abs(r - py) <= _EPS:  # a vertex on the row: horizontal edges and apexes
                    lo, hi = min(lo, px), max(hi, px)
            c0 = max(int(np.ceil(lo - _EPS)) if lo < np.inf else w, 0)
            c1 = min(int(np.floor(hi + _EPS)) if hi > -np.inf else -1, w - 1)
            if c1 >= c0:
                acc[row, c0] += 1
                acc[row, c1 + 1] -= 1


def rasterize_silhouette(vertices, faces, camera: Camera) -> np.ndarray:
    """(V, 3) world vertices, (F, 3) faces -> (H, W) bool silhouette in ``camera``."""
    uv, z = camera.project_with_depth(vertices)
    return _coverage(uv, z, np.asarray(faces, np.int64).reshape(-1, 3), 1e-3, camera.image_size)
