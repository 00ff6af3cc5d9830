"""Exact, vectorised silhouette rasterisation of a triangle mesh in any camera.

A pixel is covered when its centre lies inside (or on the edge of) a projected
triangle. Triangles are binned by bounding-box size and tested against their box's
pixel centres in bulk with numpy, which avoids the overlap cancellation of a single
``cv2.fillPoly`` call and is faster than one ``cv2.fillConvexPoly`` per triangle.
"""

from __future__ import annotations

import numpy as np

from calib.camera import Camera

_CANDIDATE_BUDGET = 2_000_000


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
    mask = np.zeros(h * w, dtype=bool)
    tris = np.asarray(tris, float).reshape(-1, 3, 2)
    lo = np.ceil(tris.min(axis=1) - 1e-9)
    hi = np.floor(tris.max(axis=1) + 1e-9)
    lo = np.maximum(lo, 0)
    hi = np.minimum(hi, [w - 1, h - 1])
    ext = hi - lo + 1
    keep = np.all(ext >= 1, axis=1)
    tris, lo, ext = tris[keep], lo[keep].astype(np.int64), ext[keep].astype(np.int64)
    if len(tris) == 0:
        return mask.reshape(h, w)
    side = np.maximum(ext[:, 0], ext[:, 1])
    bins = np.maximum(0, np.ceil(np.log2(side)).astype(int))
    for b in np.unique(bins):
        k = 1 << int(b)
        idx = np.flatnonzero(bins == b)
        step = max(1, _CANDIDATE_BUDGET // (k * k))
        for s in range(0, len(idx), step):
            _fill_bin(mask, tris[idx[s:s + step]], lo[idx[s:s + step]], k, w, h)
    return mask.reshape(h, w)


def _fill_bin(mask, tris, lo, k, w, h):
    """Test a k x k grid of pixel centres from each triangle's box corner; set the covered ones."""
    g = np.arange(k)
    gx, gy = np.meshgrid(g, g)
    px = lo[:, None, 0] + gx.ravel()[None]  # (T, k*k)
    py = lo[:, None, 1] + gy.ravel()[None]
    a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]

    def edge(p, q):
        return ((q[:, 0] - p[:, 0])[:, None] * (py - p[:, 1, None])
                - (q[:, 1] - p[:, 1])[:, None] * (px - p[:, 0, None]))

    e0, e1, e2 = edge(a, b), edge(b, c), edge(c, a)
    eps = 1e-9
    inside = (((e0 >= -eps) & (e1 >= -eps) & (e2 >= -eps)) | ((e0 <= eps) & (e1 <= eps) & (e2 <= eps)))
    area = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    inside &= (np.abs(area) > 1e-12)[:, None]
    inside &= (px < w) & (py < h)
    mask[(py[inside] * w + px[inside])] = True


def rasterize_silhouette(vertices, faces, camera: Camera) -> np.ndarray:
    """(V, 3) world vertices, (F, 3) faces -> (H, W) bool silhouette in ``camera``."""
    return rasterize_triangles(project_triangles(vertices, faces, camera), camera.image_size)
