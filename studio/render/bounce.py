"""The bounce light a shadow takes away, for the fast renders (docs/render/fast.md).

In Cycles the caster is shadow-only: it blocks the shadow rays to the lights from every
receiver point, the bounce points of indirect paths included, but not the diffuse rays
between receivers. So where it removes direct light ``D0(q)`` ("direct per albedo", the
irradiance the receivers' colour multiplies) from receiver points q, the light those points
bounce is lost too, and with it the light that bounces once more:

    lost_1(x) = sum_q albedo_q D0(q) F(x, q),   lost_2(x) = sum_q albedo_q lost_1(q) F(x, q)

with ``F(x, q) = A_q cos_x cos_q / (pi r^2 + A_q)`` the form factor from point x to the patch
of area ``A_q`` around q (regularised where r^2 is below the patch's size), times the
receivers' mutual visibility. A pixel seeing receiver point p loses ``albedo_p (lost_1 +
lost_2)(p)`` of bounce light. The receivers do not move, so every F is computed once: among
``patches`` area-weighted sample points of the receivers, and from those to the receiver point
of every ``stride``-th pixel; the per-pixel loss is interpolated within each receiver.

Units: a light's ``D0`` is its ``cos / r^2`` (times its own receivers' visibility) times a
scale ``c_k`` fitted to the static direct render of that light (``direct_k = albedo c_k
cos / r^2`` over its lit pixels), so the correction is in the renders' own units.
"""

from __future__ import annotations

import numpy as np

from studio.render.layout import Receiver
from studio.render.shadow_masks import EPS, ReceiverHits

CHUNK = 1 << 20  # point pairs per visibility batch
NEAR = 0.4  # metres: the first bounce from nearer receivers is gathered by rays, from farther ones by patches


def sample_patches(recvs: list[Receiver], n: int, seed: int = 0, center=None, reach=2.0):
    """``n`` sample patches of the receivers: ((M, 3) points, (M, 3) unit normals, (M,) areas m^2,
    (M, 3) albedos), world.

    Uniform by area without ``center``; with it ((3,) world, where the subject is), denser near it:
    points are drawn with density proportional to ``1 / (1 + (d / reach)^2)`` of their distance d,
    and each patch's area is the share of the surface it stands for (so sums over patches stay
    unbiased), which puts the patches where shadows and close receivers (the bunny) are.
    """
    rng = np.random.default_rng(seed)
    tris = np.concatenate([r.vertices[r.faces] for r in recvs])
    normal = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    tri_area = 0.5 * np.linalg.norm(normal, axis=1)
    color = np.concatenate([np.broadcast_to(np.asarray(r.color, float), (len(r.faces), 3)) for r in recvs])
    k = n if center is None else 20 * n                   # candidates, uniform by area
    pick = rng.choice(len(tris), k, p=tri_area / tri_area.sum())
    u, v = rng.random((2, k))
    flip = u + v > 1
    u, v = np.where(flip, 1 - u, u), np.where(flip, 1 - v, v)
    t = tris[pick]
    pts = t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + v[:, None] * (t[:, 2] - t[:, 0])
    area = np.full(k, tri_area.sum() / k)
    if center is not None:
        centers = np.asarray(center, float).reshape(-1, 3)
        reaches = np.broadcast_to(np.asarray(reach, float), (len(centers),))
        w = sum(1.0 / (1.0 + np.sum((pts - c) ** 2, axis=1) / r ** 2) for c, r in zip(centers, reaches))
        keep = rng.choice(k, n, p=w / w.sum())
        pick, pts, area = pick[keep], pts[keep], area[keep] * w.sum() / (n * w[keep])
    nrm = normal[pick] / np.linalg.norm(normal[pick], axis=1, keepdims=True)
    return pts, nrm, area, color[pick]


def form_factors(x, nx, q, nq, area, occluders, beyond: float = 0.0) -> np.ndarray:
    """(X, M) float32: form factors from points ``x`` (X, 3) (normals ``nx``) to patches ``q`` (M, 3)
    (normals ``nq``, areas ``area`` (M,)), zero where either faces away, where ``occluders`` (an open3d
    RaycastingScene of the receivers) block the segment, or nearer than ``beyond`` m; all world."""
    import open3d as o3d

    out = np.zeros((len(x), len(q)), np.float32)
    rows = max(1, CHUNK // max(len(q), 1))
    for i in range(0, len(x), rows):
        d = q[None] - x[i:i + rows, None]                      # (r, M, 3) from x to q
        r2 = np.sum(d * d, axis=2)
        with np.errstate(invalid="ignore", divide="ignore"):
            cx = np.einsum("rmk,rk->rm", d, nx[i:i + rows]) / np.sqrt(r2)
            cq = -np.einsum("rmk,mk->rm", d, nq) / np.sqrt(r2)
        f = np.where((cx > 0) & (cq > 0) & (r2 >= beyond * beyond), area[None] * cx * cq / (np.pi * r2 + area[None]), 0.0)
        ri, mi = np.nonzero(f > 0)
        if len(ri):
            org = x[i + ri] + EPS * nx[i + ri]
            seg = q[mi] + EPS * nq[mi] - org
            rays = np.c_[org, seg].astype(np.float32)
            hit = occluders.test_occlusions(o3d.core.Tensor(rays), tnear=0.0, tfar=1.0 - 1e-4).numpy()
            f[ri[hit.astype(bool)], mi[hit.astype(bool)]] = 0.0
        out[i:i + rows] = f
    return out


def cosine_directions(normals, k: int, rng) -> np.ndarray:
    """(N, k, 3) unit directions, cosine-weighted about each of ``normals`` (N, 3): a jittered
    sqrt(k) x sqrt(k) stratification of the disc (concentric map), lifted to the hemisphere and
    turned by a random angle per point (so that neighbouring points do not share a pattern)."""
    m = max(1, int(round(np.sqrt(k))))
    i, j = np.meshgrid(np.arange(m), np.arange(m), indexing="ij")
    u = (np.stack([i.ravel(), j.ravel()], 1)[None] + rng.random((len(normals), m * m, 2))) / m * 2 - 1
    a, b = u[..., 0], u[..., 1]
    big = np.abs(a) > np.abs(b)
    r = np.where(big, a, b)
    with np.errstate(divide="ignore", invalid="ignore"):
        phi = np.nan_to_num(np.where(big, np.pi / 4 * b / a, np.pi / 2 - np.pi / 4 * a / b))
    phi = phi + rng.random((len(normals), 1)) * 2 * np.pi
    x, y = r * np.cos(phi), r * np.sin(phi)
    z = np.sqrt(np.maximum(0.0, 1 - x * x - y * y))
    n = np.asarray(normals, float)
    e1, e2 = perpendicular_basis(n)
    return x[..., None] * e1[:, None] + y[..., None] * e2[:, None] + z[..., None] * n[:, None]


def perpendicular_basis(normal) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3), (N, 3): two unit vectors perpendicular to each of ``normal`` (N, 3) and to each other."""
    n = normal / np.linalg.norm(normal, axis=-1, keepdims=True)
    helper = np.where(np.abs(n[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    a = np.cross(n, helper)
    a /= np.linalg.norm(a, axis=-1, keepdims=True)
    return a, np.cross(n, a)


def facing(normals, points, toward) -> np.ndarray:
    """(N, 3) unit normals turned to the side of (3,) ``toward``, at (N, 3) ``points``."""
    s = np.sign(np.sum(normals * (np.asarray(toward, float) - points), axis=1))
    return normals * np.where(s == 0, 1.0, s)[:, None]


class BounceTransfer:
    """The static form factors of a view and its receivers, and the bounce light lost per frame.

    Two bounces, as Cycles renders them (``diffuse_bounces`` = 2 in :func:`studio.render.cycles.configure_cycles`).
    Per frame only the shadowed patches (few) feed the first bounce, so the products use those rows
    only; the second bounce, smooth, is gathered through a subset of ``patches // SECOND_EVERY``.

    Args:
        hits: the receiver hits of the view's pixels, at their centres; ``stride``: the pixel
            step of the points where the loss is computed (interpolated between them).
        recvs: the receivers; ``occluders``: an open3d RaycastingScene of them.
        light: (3,) world, the light the patches' normals face (their lit side).
        patches: the number of sample patches M; ``center``: (3,) world, where they are densest
            (:func:`sample_patches`).
    Attributes: ``points``, ``normals`` (M, 3) world, ``area`` (M,), ``albedo`` (M, 3).
    """

    SECOND_EVERY = 5

    def __init__(self, hits: ReceiverHits, recvs: list[Receiver], occluders, light, patches: int = 3000,
                 stride: int = 4, seed: int = 0, center=None, reach=2.0, gather: int = 64):
        self.points, n, self.area, albedo = sample_patches(recvs, patches, seed, center, reach)
        self.albedo = albedo.astype(np.float32)
        self.normals = facing(n, self.points, light)
        self.shape, self.stride = hits.rid.shape, int(stride)
        h, w = self.shape
        ys, xs = np.arange(stride // 2, h, stride), np.arange(stride // 2, w, stride)
        self.grid = (len(ys), len(xs))
        self.grid_rid = hits.rid[np.ix_(ys, xs)]
        ok = self.grid_rid.ravel() >= 0
        self.grid_ok = np.flatnonzero(ok)
        gp = hits.points[np.ix_(ys, xs)].reshape(-1, 3)[ok]
        gn = hits.normals[np.ix_(ys, xs)].reshape(-1, 3)[ok]
        sub = np.arange(0, len(self.points), self.SECOND_EVERY)  # the patches are in random order already
        p, nq, a = self.points, self.normals, self.area
        self._gather(gp, gn, recvs, gather, np.random.default_rng(seed + 7))
        self.f_px = form_factors(gp, gn, p, nq, a, occluders, beyond=NEAR).T.copy()  # (M, X), the far field
        self.f_ps = form_factors(p[sub], nq[sub], p, nq, a, occluders).T.copy()     # (M, S): patch -> subset patch
        self.f_xs = form_factors(gp, gn, p[sub], nq[sub], a[sub] * (len(p) / len(sub)), occluders)  # (X, S)
        self.albedo_sub = self.albedo[sub]
        self._rids = [int(r) for r in np.unique(hits.rid[hits.rid >= 0])]
        self._grid_masks = [(self.grid_rid == r).astype(np.float32) for r in self._rids]
        self._slot_pixels = [np.flatnonzero(hits.rid.ravel() == r) for r in self._rids]
        colours = {r.rid: np.asarray(r.color, np.float32) for r in recvs}
        self.pixel_albedo = np.zeros((h, w, 3), np.float32)
        for rid, c in colours.items():
            self.pixel_albedo[hits.rid == rid] = c

    def _gather(self, gp, gn, recvs, k: int, rng) -> None:
        """The first bounce's static part: ``k`` stratified cosine-weighted rays from each grid point
        ``gp`` (X, 3) (normals ``gn``) to the receivers; their hits' points, normals (facing the grid
        point), albedos and grid point (``gather_*``)."""
        import open3d as o3d

        scene = o3d.t.geometry.RaycastingScene()
        ids = [scene.add_triangles(o3d.core.Tensor(np.asarray(r.vertices, np.float32)),
                                   o3d.core.Tensor(np.asarray(r.faces, np.uint32))) for r in recvs]
        colour = np.zeros((max(ids) + 1, 3))
        for i, r in zip(ids, recvs):
            colour[i] = r.color
        d = cosine_directions(gn, k, rng)                                  # (X, k', 3), k' = round(sqrt k)^2
        k = d.shape[1]
        d = d.reshape(-1, 3)
        org = np.repeat(gp + EPS * gn, k, axis=0)
        ans = scene.cast_rays(o3d.core.Tensor(np.c_[org, d].astype(np.float32)))
        t = ans["t_hit"].numpy()
        hit = t < NEAR  # the near field; the patches give the rest (module doc)
        y = org[hit] + t[hit, None] * d[hit]
        ny = ans["primitive_normals"].numpy()[hit].astype(float)
        ny *= np.where(np.sum(ny * d[hit], axis=1) > 0, -1.0, 1.0)[:, None]
        self.gather_x = np.repeat(np.arange(len(gp)), k)[hit]
        self.gather_y, self.gather_ny, self.gather_k = y, ny, k
        self.gather_albedo = colour[ans["geometry_ids"].numpy()[hit].astype(np.int64)].astype(np.float32)

    def first_bounce(self, hits, weight, vis) -> np.ndarray:
        """(X, 3) float32: the first bounce lost at the grid points, from gather hits ``hits`` (R,) int:
        their unshadowed direct light ``weight`` (R,) (per albedo, over ``gather_k``) and visibility
        ``vis`` (R,) through the caster."""
        lost = weight * (1.0 - np.asarray(vis, float))
        x, n = self.gather_x[hits], len(self.grid_ok)
        return np.stack([np.bincount(x, lost * self.gather_albedo[hits, c], minlength=n)
                         for c in range(3)], axis=1).astype(np.float32)

    def lost(self, d0, first) -> np.ndarray:
        """(H, W, 3) float32: the bounce light lost (two bounces) when the patches lose ``d0`` (M,) or
        (M, 3) of direct light per albedo; ``first`` (X, 3): the first bounce (:meth:`first_bounce`)."""
        d0 = np.asarray(d0, np.float32).reshape(len(self.points), -1)
        b0 = np.broadcast_to(d0, (len(d0), 3)) * self.albedo       # (M, 3) the light they no longer bounce
        nz = np.flatnonzero(b0.any(axis=1))                        # few: the shadowed patches
        b0 = b0[nz]
        far = self.f_px[nz].T @ b0
        second = self.f_xs @ (self.f_ps[nz].T @ b0 * self.albedo_sub)
        grid = np.zeros((*self.grid, 3), np.float32)
        grid.reshape(-1, 3)[self.grid_ok] = first + far + second
        return self._upsample(grid) * self.pixel_albedo

    def _upsample(self, grid) -> np.ndarray:
        """(gh, gw, 3) values at the grid points -> (H, W, 3), interpolated among points of the same
        receiver (a normalised bilinear interpolation per receiver; a wider one where a pixel's own
        receiver has no grid point next to it)."""
        import cv2

        h, w = self.shape
        stack = np.concatenate([np.concatenate([grid * m[..., None], m[..., None]], axis=2)
                                for m in self._grid_masks], axis=2)           # (gh, gw, 4 R)
        near = cv2.resize(stack, (w, h), interpolation=cv2.INTER_LINEAR).reshape(-1, len(self._rids), 4)
        wide = cv2.resize(cv2.GaussianBlur(stack, (0, 0), 1.5), (w, h),
                          interpolation=cv2.INTER_LINEAR).reshape(-1, len(self._rids), 4)
        out = np.zeros((h * w, 3), np.float32)
        for slot, idx in enumerate(self._slot_pixels):
            a, b = near[idx, slot], wide[idx, slot]
            with np.errstate(invalid="ignore", divide="ignore"):
                out[idx] = np.where((a[:, 3] > 0.05)[:, None], a[:, :3] / a[:, 3:],
                                    np.where((b[:, 3] > 1e-4)[:, None], b[:, :3] / b[:, 3:], 0.0))
        return out.reshape(h, w, 3)
