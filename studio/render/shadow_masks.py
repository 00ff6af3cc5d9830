"""Scene-space shadow masks for metrics: which visible receiver pixels the subject shadows.

Exact ray casting with open3d's ``RaycastingScene``: every pixel's camera ray (with the
camera's distortion, so masks match the distorted final frame) hits a receiver
(floor, wall, bunny); from that point a ray goes to the light and is tested

- against the caster mesh (the hull or the true mesh): :func:`mesh_shadow`;
- against the gobo: the point is shadowed when it lies beyond the gobo's plane and
  its projection into the canonical shadow camera at the light lands on an occupied
  texel (bilinear, >= 0.5): :func:`gobo_shadow`. The gobo's plane, seen from the light,
  *is* that camera's image, so this is exact.

Pixels that the light cannot reach anyway (facing away, or shadowed by the receivers
themselves, e.g. the bunny's own shadow) are reported separately in ``lit`` so that a
metric can ignore them: the subject's shadow cannot show there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from calib.camera import Camera
from calib.virtual import CanonicalFrame
from studio.render.layout import Receiver

EPS = 1e-4  # metres: ray offset off a surface


@dataclass(frozen=True)
class ReceiverHits:
    """What each pixel of a camera sees: (H, W, 3) float world points (NaN = nothing),
    (H, W) int receiver id (-1 = nothing), (H, W, 3) float unit normals facing the camera."""

    points: np.ndarray
    rid: np.ndarray
    normals: np.ndarray

    @property
    def valid(self) -> np.ndarray:
        """(H, W) bool: the pixel sees a receiver."""
        return self.rid >= 0


def _triangle_scene(meshes):
    """An open3d RaycastingScene of [(vertices (V, 3) world, faces (F, 3))] and their geometry ids."""
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    ids = [scene.add_triangles(o3d.core.Tensor(np.asarray(v, np.float32)),
                               o3d.core.Tensor(np.asarray(f, np.uint32))) for v, f in meshes]
    return scene, ids


def cast_receivers(camera: Camera, recvs: list[Receiver], offset=(0.0, 0.0)) -> ReceiverHits:
    """Cast one ray per pixel of ``camera`` against the receivers, through the pixel centre
    moved by ``offset``: (2,) pixels for every pixel, or (H, W, 2) per pixel (sub-pixel rays)."""
    import open3d as o3d

    w, h = camera.image_size
    u, v = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))
    px = np.stack([u, v], axis=-1) + np.broadcast_to(np.asarray(offset, float), (h, w, 2))
    d = camera.rays(px.reshape(-1, 2))
    scene, ids = _triangle_scene([(r.vertices, r.faces) for r in recvs])
    rays = np.c_[np.broadcast_to(camera.center, d.shape), d].astype(np.float32)
    ans = scene.cast_rays(o3d.core.Tensor(rays))
    t = ans["t_hit"].numpy().astype(float)
    gid = ans["geometry_ids"].numpy().astype(np.int64)
    hit = np.isfinite(t)
    rid = np.full(len(d), -1, np.int64)
    lookup = {int(i): r.rid for i, r in zip(ids, recvs)}
    rid[hit] = [lookup[int(i)] for i in gid[hit]] if hit.any() else []
    pts = np.full(d.shape, np.nan)
    pts[hit] = camera.center + t[hit, None] * d[hit]
    n = ans["primitive_normals"].numpy().astype(float)
    flip = np.sum(n * d, axis=1) > 0
    n[flip] *= -1
    n[~hit] = np.nan
    return ReceiverHits(pts.reshape(h, w, 3), rid.reshape(h, w), n.reshape(h, w, 3))


def _occluded(points, light, meshes) -> np.ndarray:
    """(N,) bool: the segment from each of ``points`` (N, 3) world to ``light`` (3,) hits ``meshes``."""
    import open3d as o3d

    p = np.asarray(points, float).reshape(-1, 3)
    out = np.zeros(len(p), bool)
    ok = np.all(np.isfinite(p), axis=1)
    if not ok.any() or not meshes:
        return out
    to_l = np.asarray(light, float) - p[ok]
    dist = np.linalg.norm(to_l, axis=1)
    d = to_l / dist[:, None]
    rays = np.c_[p[ok] + EPS * d, d].astype(np.float32)
    scene, _ = _triangle_scene(meshes)
    t_hit = scene.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy()
    out[ok] = t_hit < dist - 2 * EPS
    return out


def mesh_shadow(points, light, vertices, faces) -> np.ndarray:
    """(N,) bool: ``points`` (N, 3) world lie in the shadow of the mesh ((V, 3) world, (F, 3)) from ``light``."""
    return _occluded(points, light, [(vertices, faces)])


def gobo_shadow(points, light, frame: CanonicalFrame, texture, distance: float) -> np.ndarray:
    """(N,) bool: ``points`` (N, 3) world lie in the shadow of the gobo (canonical ``texture``
    (N, N), 255 = occluder, on ``frame``'s plane for ``light`` (3,)) at ``distance`` m from the light."""
    p = np.asarray(points, float).reshape(-1, 3)
    out = np.zeros(len(p), bool)
    ok = np.all(np.isfinite(p), axis=1)
    cam = frame.camera(light)
    uv, z = cam.project_with_depth(p[ok], distort=False)
    tex = np.asarray(texture, np.float32)
    tex = tex / 255.0 if np.asarray(texture).dtype == np.uint8 else tex
    occ = bilinear(tex, uv)
    out[ok] = (z > distance) & (occ >= 0.5)
    return out


def bilinear(image, uv) -> np.ndarray:
    """(H, W) float image sampled at (N, 2) pixels (pixel-centre convention), 0 outside -> (N,) float."""
    img = np.pad(np.asarray(image, float), 1)
    h, w = img.shape
    x = np.nan_to_num(np.asarray(uv, float)[:, 0] + 1, nan=-10.0)
    y = np.nan_to_num(np.asarray(uv, float)[:, 1] + 1, nan=-10.0)
    inside = (x >= 0) & (x <= w - 1) & (y >= 0) & (y <= h - 1)
    x, y = np.clip(x, 0, w - 1.001), np.clip(y, 0, h - 1.001)
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    fx, fy = x - x0, y - y0
    val = (img[y0, x0] * (1 - fx) * (1 - fy) + img[y0, x0 + 1] * fx * (1 - fy)
           + img[y0 + 1, x0] * (1 - fx) * fy + img[y0 + 1, x0 + 1] * fx * fy)
    return np.where(inside, val, 0.0)


def lit_mask(hits: ReceiverHits, light, recvs: list[Receiver]) -> np.ndarray:
    """(H, W) bool: receiver pixels facing ``light`` (3,) and not shadowed by the receivers themselves."""
    pts = hits.points.reshape(-1, 3)
    n = hits.normals.reshape(-1, 3)
    valid = hits.valid.ravel()
    facing = np.zeros(len(pts), bool)
    facing[valid] = np.sum(n[valid] * (np.asarray(light, float) - pts[valid]), axis=1) > 0
    lit = facing.copy()
    lit[facing] = ~_occluded(pts[facing] + EPS * n[facing], light, [(r.vertices, r.faces) for r in recvs])
    return lit.reshape(hits.rid.shape)
