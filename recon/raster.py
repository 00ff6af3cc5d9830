"""Exact, vectorised silhouette rasterisation of a triangle mesh in any camera.

A pixel is covered when its centre lies inside (or on the edge of) a projected
triangle. Every triangle is cut into the pixel rows it spans; each (triangle, row)
pair gives one span of covered columns, and the spans are accumulated as +1/-1 marks
and a cumulative sum per row. Overlaps add up instead of cancelling (the trap of a
single ``cv2.fillPoly`` call), and the cost grows with rows, not pixels.
"""

from __future__ import annotations

import numpy as np

from calib.camera import Camera

_ROW_BUDGET = 1_000_000  # (triangle, row) pairs processed at once
_EPS = 1e-9


def project_triangles(vertices, faces, camera: Camera, near: float = 1e-3) -> np.ndarray:
    """(V, 3) world vertices, (F, 3) int faces -> (F', 3, 2) pixel triangles in front of the camera.

    Vertices are projected with distortion; triangles with a vertex closer than
    ``near`` metres (or behind the camera) are dropped.
    """
    uv, z = camera.project_with_depth(vertices)
    faces = np.asarray(faces, np.int64).reshape(-1, 3)
    ok = np.all(z[faces] > near, axis=1)
    return uv[faces[ok]]


def rasterize_triangles(tris, image_size) -> np.ndarray:
    """(F, 3, 2) pixel triangles -> (H, W) bool coverage at pixel centres."""
    w, h = image_size
    tris = np.asarray(tris, float).reshape(-1, 3, 2)
    x, y = tris[..., 0], tris[..., 1]
    x0, x1, x2, y0_, y1_, y2_ = x[:, 0], x[:, 1], x[:, 2], y[:, 0], y[:, 1], y[:, 2]
    area = (x1 - x0) * (y2_ - y0_) - (y1_ - y0_) * (x2 - x0)
    ok = np.abs(area) > 1e-12  # also False for NaN vertices
    y0 = np.maximum(np.ceil(np.minimum(np.minimum(y0_, y1_), y2_) - _EPS), 0)
    y1 = np.minimum(np.floor(np.maximum(np.maximum(y0_, y1_), y2_) + _EPS), h - 1)
    ok &= (y1 >= y0) & (np.maximum(np.maximum(x0, x1), x2) >= -_EPS)
    ok &= np.minimum(np.minimum(x0, x1), x2) <= w - 1 + _EPS
    x, y = x[ok], y[ok]
    y0, y1 = y0[ok].astype(np.int64), y1[ok].astype(np.int64)
    acc = np.zeros(h * (w + 1), np.int64)
    counts = y1 - y0 + 1
    ends = np.cumsum(counts)
    start = 0
    while start < len(counts):
        base = ends[start] - counts[start]
        stop = max(start + 1, int(np.searchsorted(ends, base + _ROW_BUDGET, side="right")))
        _add_spans(acc, x[start:stop], y[start:stop], y0[start:stop], counts[start:stop], w, h)
        start = stop
    return np.cumsum(acc.reshape(h, w + 1), axis=1)[:, :w] > 0


def _add_spans(acc, x, y, y0, counts, w, h):
    """Mark the covered column span of every (triangle, row) pair: +1 at its start, -1 after its end.

    ``x``, ``y``: (T, 3) vertex pixel coordinates; ``y0``: (T,) first row; ``counts``: (T,) rows.
    """
    tri = np.repeat(np.arange(len(counts)), counts)
    row = np.arange(len(tri)) - np.repeat(np.cumsum(counts) - counts, counts) + y0[tri]
    X, Y, r = x[tri], y[tri], row.astype(float)
    lo = np.full(len(tri), np.inf)
    hi = np.full(len(tri), -np.inf)
    for i, j in ((0, 1), (1, 2), (2, 0)):
        py, qy, px, qx = Y[:, i], Y[:, j], X[:, i], X[:, j]
        dy = qy - py
        crosses = ((r - py) * (r - qy) <= _EPS) & (np.abs(dy) > 1e-12)
        with np.errstate(divide="ignore", invalid="ignore"):
            xi = px + (r - py) * (qx - px) / dy
        lo = np.where(crosses, np.minimum(lo, xi), lo)
        hi = np.where(crosses, np.maximum(hi, xi), hi)
        on_row = np.abs(r - py) <= _EPS  # a vertex on the row: horizontal edges and apexes
        lo = np.where(on_row, np.minimum(lo, px), lo)
        hi = np.where(on_row, np.maximum(hi, px), hi)
    c0 = np.maximum(np.ceil(lo - _EPS), 0).astype(np.int64)
    c1 = np.minimum(np.floor(hi + _EPS), w - 1).astype(np.int64)
    good = c1 >= c0
    row, c0, c1 = row[good], c0[good], c1[good]
    n = h * (w + 1)
    acc += np.bincount(row * (w + 1) + c0, minlength=n)
    acc -= np.bincount(row * (w + 1) + c1 + 1, minlength=n)


def rasterize_silhouette(vertices, faces, camera: Camera) -> np.ndarray:
    """(V, 3) world vertices, (F, 3) faces -> (H, W) bool silhouette in ``camera``."""
    return rasterize_triangles(project_triangles(vertices, faces, camera), camera.image_size)
