"""Exact silhouette rasterisation of a triangle mesh in any camera.

A pixel is covered when its centre lies inside (or on the edge of) a projected
triangle. Every triangle is cut into the pixel rows it spans; each (triangle, row)
pair gives one span of covered columns, and the spans are accumulated as +1/-1 marks
and a cumulative sum per row. Overlaps add up instead of cancelling (the trap of a
single ``cv2.fillPoly`` call), and the cost grows with rows, not pixels. The span loop
is compiled with numba (:func:`_span_marks`); its first call in a process compiles it
(a few seconds, then cached on disk) or loads it (about half a second). The same loop in
numpy (:func:`_span_marks_np`, the same marks) serves a process's first rasters, until
they have cost as much as that start-up (:func:`_coverage`).
"""

from __future__ import annotations

import time

import numpy as np

from calib.camera import Camera

_EPS = 1e-9


def rasterize_triangles(tris, image_size) -> np.ndarray:
    """(F, 3, 2) pixel triangles -> (H, W) bool coverage at pixel centres."""
    tris = np.asarray(tris, np.float64).reshape(-1, 3, 2)
    faces = np.arange(3 * len(tris), dtype=np.int64).reshape(-1, 3)
    return _coverage(tris.reshape(-1, 2), np.ones(3 * len(tris)), faces, 0.0, image_size)


NUMPY_SPANS = 2_000_000  # up to this many (triangle, row) spans in one raster, numpy may mark them
NUMBA_START_S = 0.5  # numba's start-up in a process (import, kernel load): numpy is used until it has spent this
_numpy_s = 0.0


def _coverage(uv, z, faces, near: float, image_size) -> np.ndarray:
    """(V, 2) pixels, (V,) depths, (F, 3) faces -> (H, W) bool; faces with a depth <= ``near`` are skipped.

    Two implementations give the same marks (tests/recon/test_raster.py): the numba kernel
    (:func:`_span_marks_py`, about 1.5 ms for a 50k-triangle hull at 128^2) and numpy (:func:`_span_marks_np`,
    about 10 ms, but no start-up). A process uses numpy until its rasters have cost as much as numba's
    start-up (``NUMBA_START_S``), then numba: a short run (the canonical shadows of a few frames) never
    loads numba, a long one pays at most twice the better choice.
    """
    global _numpy_s
    w, h = image_size
    acc = np.zeros((h, w + 1), np.int32)
    uv = np.ascontiguousarray(uv, np.float64).reshape(-1, 2)
    z = np.ascontiguousarray(z, np.float64).reshape(-1)
    faces = np.ascontiguousarray(faces, np.int64).reshape(-1, 3)
    done = False
    if _KERNEL is None and _numpy_s < NUMBA_START_S:
        t = time.perf_counter()
        done = _span_marks_np(uv, z, faces, float(near), acc, NUMPY_SPANS)
        _numpy_s += time.perf_counter() - t
    if not done:
        _span_marks()(uv, z, faces, float(near), acc)
    return np.cumsum(acc, axis=1)[:, :w] > 0


def _span_marks_np(uv, z, faces, near, acc, max_spans: int) -> bool:
    """:func:`_span_marks_py` in numpy, the same arithmetic on all (triangle, row) spans at once.

    Returns False (and marks nothing) when there are more than ``max_spans`` spans: the compiled
    kernel is then faster than numpy's temporaries. Its first use in a process costs numba's start-up
    (about half a second), which a few small rasters (the canonical shadows) should not pay.
    """
    h, w1 = acc.shape
    w = w1 - 1
    if len(faces) == 0:
        return True
    u, v = np.ascontiguousarray(uv[:, 0]), np.ascontiguousarray(uv[:, 1])
    f = [np.ascontiguousarray(faces[:, k]) for k in range(3)]
    X = [u.take(fk) for fk in f]                                      # 1-D per corner: numpy reduces
    Y = [v.take(fk) for fk in f]                                      # those faster than (F, 3) rows
    zn = [z.take(fk) > near for fk in f]
    with np.errstate(invalid="ignore"):
        area = (X[1] - X[0]) * (Y[2] - Y[0]) - (Y[1] - Y[0]) * (X[2] - X[0])
        ok = zn[0] & zn[1] & zn[2] & (np.abs(area) > 1e-12)
        ok &= ~((np.maximum(np.maximum(X[0], X[1]), X[2]) < -_EPS) | (np.minimum(np.minimum(X[0], X[1]), X[2]) > w - 1 + _EPS))
    t = np.flatnonzero(ok)
    if len(t) == 0:
        return True
    X = [x.take(t) for x in X]
    Y = [y.take(t) for y in Y]
    r0 = np.clip(np.ceil(np.minimum(np.minimum(Y[0], Y[1]), Y[2]) - _EPS), 0, h).astype(np.int64)  # clipped as
    r1 = np.clip(np.floor(np.maximum(np.maximum(Y[0], Y[1]), Y[2]) + _EPS), -1, h - 1).astype(np.int64)  # floats
    n = np.maximum(r1 - r0 + 1, 0)
    total = int(n.sum())
    if total > max_spans:
        return False
    if total == 0:
        return True
    which = np.repeat(np.arange(len(t)), n)
    start = np.cumsum(n) - n
    row = r0.take(which) + (np.arange(total) - start.take(which))
    r = row.astype(np.float64)
    X = [x.take(which) for x in X]
    Y = [y.take(which) for y in Y]
    lo = np.full(total, np.inf)
    hi = np.full(total, -np.inf)
    for e in range(3):
        px, py, qx, qy = X[e], Y[e], X[(e + 1) % 3], Y[(e + 1) % 3]
        dy = qy - py
        cross = ((r - py) * (r - qy) <= _EPS) & (np.abs(dy) > 1e-12)
        with np.errstate(divide="ignore", invalid="ignore"):
            xi = px + (r - py) * (qx - px) / dy
        lo = np.where(cross, np.minimum(lo, xi), lo)
        hi = np.where(cross, np.maximum(hi, xi), hi)
        apex = np.abs(r - py) <= _EPS  # a vertex on the row: horizontal edges and apexes
        lo = np.where(apex, np.minimum(lo, px), lo)
        hi = np.where(apex, np.maximum(hi, px), hi)
    with np.errstate(invalid="ignore"):
        c0 = np.clip(np.ceil(lo - _EPS), 0, w).astype(np.int64)  # lo = inf: w, nothing drawn
        c1 = np.clip(np.floor(hi + _EPS), -1, w - 1).astype(np.int64)
    keep = c1 >= c0
    row, c0, c1 = row[keep], c0[keep], c1[keep]
    marks = np.bincount(row * w1 + c0, minlength=h * w1) - np.bincount(row * w1 + c1 + 1, minlength=h * w1)
    acc += marks.reshape(h, w1).astype(np.int32)
    return True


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
