"""Fast preview renders: Cycles once per layout, then a ray cast per frame (issue 12, part 4).

The receivers (floor, walls, bunny) and the lights do not move; only the subject's shadow
does. :class:`FastRenderer` therefore path-traces the static scene once, without the
subject (variant ``none`` of :class:`studio.render.scene.ShadowScene`):

- ``full``: every light, every bounce (the ``none`` render itself);
- ``direct[k]``: light k alone with no bounces: Diffuse Direct x Diffuse Color of light k
  (the receivers are plain diffuse, so there is no glossy part).

Each frame is then composed as ``full - sum_k (1 - V_k) * direct[k] - lost`` (clipped at 0),
where ``V_k`` in [0, 1] is light k's visibility through the frame's caster, per pixel:
from each receiver point a pixel sees, a shadow ray to the light is tested against the
hull mesh (open3d ``RaycastingScene.test_occlusions``, only for the rays that meet the mesh's
bounding box) or passes through the gobo's plane, where the canonical texture, bilinear, is
its occlusion (soft occupancy, not a threshold: the same as the Cycles gobo's
transparent/opaque mix). Rays per pixel: the pixel centre's, and where a pixel or a neighbour
is partly shadowed (the shadow's edges) ``supersample`` x ``supersample`` jittered sub-pixel
rays (Cycles averages many sub-pixel samples), times ``light_samples`` stratified points on a
light of radius > 0 (fixed seed), weighted by the receiver's own unshadowed irradiance
``cos / r^2``. ``lost`` is the bounce light the shadowed receivers no longer give
(:mod:`studio.render.bounce`, ``indirect="bounce"``).

Left out (docs/render/fast.md): the light the subject itself would bounce and its occlusion of
indirect light (the Cycles caster is shadow-only, so the Cycles renders leave them out too),
and glossy reflections (none here: the receivers are diffuse).

The image is the undistorted pinhole plate of the render camera, like Cycles':
the render stage applies :func:`studio.render.blender_camera.distort_render` and
composites the subject over it.
"""

from __future__ import annotations

import time

import numpy as np

from calib.camera import Camera
from calib.errors import InputError
from calib.virtual import CanonicalFrame
from studio.render.bounce import BounceTransfer, perpendicular_basis
from studio.render.gobo import gobo_distance as default_gobo_distance
from studio.render.layout import Layout, receivers
from studio.render.lights import LightSpec
from studio.render.presets import Quality
from studio.render.shadow_masks import EPS, bilinear, cast_receivers
from studio.render.scene import ShadowScene

FAST_VARIANTS = ("none", "hull", "canonical", "temporal")
INDIRECT = ("none", "bounce")  # the shadow's effect on bounce light: none, or the light the shadowed
                               # receivers no longer bounce (studio.render.bounce)


def pinhole(camera: Camera) -> Camera:
    """``camera`` without distortion: the image Cycles renders (blender_camera module doc)."""
    return camera.replace(dist=np.zeros(5)) if camera.has_distortion else camera


def subpixel_offsets(n: int, seed: int = 0, shape=None) -> list[np.ndarray]:
    """``n`` x ``n`` stratified sub-pixel offsets in (-0.5, 0.5)^2: one jittered point per stratum.

    ``shape`` = (H, W) jitters every pixel on its own (fixed ``seed``): a list of (H, W, 2);
    else one (2,) offset per stratum (its centre when n = 1).
    """
    if n < 1:
        raise InputError(f"fast render: supersample must be >= 1, got {n}")
    if n == 1:
        return [np.zeros(2) if shape is None else np.zeros((*shape, 2))]
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        for j in range(n):
            jit = rng.random(2 if shape is None else (*shape, 2))
            out.append((np.stack([np.full_like(jit[..., 0], j), np.full_like(jit[..., 1], i)], -1) + jit) / n - 0.5)
    return out


def light_points(spec: LightSpec, n: int, seed: int = 0) -> np.ndarray:
    """(M, 2) stratified points on the unit disc (concentric map of a jittered grid) for a light
    of radius > 0, M = round(sqrt(n))^2; (1, 2) zeros for a point light of radius 0."""
    if spec.radius <= 0 or n <= 1:
        return np.zeros((1, 2))
    m = max(1, int(round(np.sqrt(n))))
    rng = np.random.default_rng(seed + 1)
    i, j = np.meshgrid(np.arange(m), np.arange(m), indexing="ij")
    u = (np.stack([i.ravel(), j.ravel()], 1) + rng.random((m * m, 2))) / m * 2 - 1
    a, b = u[:, 0], u[:, 1]
    big = np.abs(a) > np.abs(b)
    r = np.where(big, a, b)
    with np.errstate(divide="ignore", invalid="ignore"):
        phi = np.where(big, np.pi / 4 * b / a, np.pi / 2 - np.pi / 4 * a / b)
    phi = np.nan_to_num(phi)
    return np.stack([r * np.cos(phi), r * np.sin(phi)], 1)


class _LightRays:
    """The static shadow rays of one light: receiver point -> light sample, with weights.

    ``pix`` (R,) flat pixel index, ``origin`` (R, 3), ``target`` (R, 3) world, ``weight`` (R,)
    (the unoccluded irradiance cos / r^2 of that sub-pixel point from that light sample, 0 where
    the receivers shadow it themselves), ``norm`` (P,) the per-pixel sum of the weights.
    """

    def __init__(self, pix, origin, target, weight, lit_pixels, shape):
        keep = weight > 0
        self.pix, self.origin, self.target, self.weight = pix[keep], origin[keep], target[keep], weight[keep]
        self.n_pixels = int(np.prod(shape))
        self.norm = np.bincount(self.pix, self.weight, minlength=self.n_pixels)
        self.rays = np.c_[self.origin, self.target - self.origin].astype(np.float32)
        self.origin32, self.ray32 = self.rays[:, :3].copy(), self.rays[:, 3:].copy()
        with np.errstate(divide="ignore"):  # for the slab test (segments_meet_box): rows x, y, z
            self.origin_rows, self.inv_ray_rows = self.origin32.T.copy(), (np.float32(1.0) / self.ray32).T.copy()
        # a pixel that Cycles lights but none of whose rays counts (its sub-pixel rays all missed
        # the receivers, or all found them self-shadowed) takes the nearest pixel's visibility
        has = self.norm > 0
        orphan = lit_pixels & ~has
        self.orphans = self.donors = np.zeros(0, np.int64)
        if orphan.any() and has.any():
            from scipy.ndimage import distance_transform_edt

            _, (iy, ix) = distance_transform_edt(~has.reshape(shape), return_indices=True)
            self.orphans = np.flatnonzero(orphan)
            self.donors = (iy * shape[1] + ix).ravel()[self.orphans]

    def visibility(self, vis_per_ray, rays=None) -> np.ndarray:
        """(P,) float: the weighted mean of ``vis_per_ray`` (R,) per pixel; 1 where no ray counts.

        With ``rays`` (indices), ``vis_per_ray`` is of those rays only, which must be all the rays
        of their pixels; the other pixels are not meaningful."""
        pix, weight = (self.pix, self.weight) if rays is None else (self.pix[rays], self.weight[rays])
        acc = np.bincount(pix, weight * vis_per_ray, minlength=self.n_pixels)
        with np.errstate(divide="ignore", invalid="ignore"):
            v = np.where(self.norm > 0, acc / self.norm, 1.0)
        v[self.orphans] = v[self.donors]
        return v


class FastRenderer:
    """Static Cycles renders of a camera, layout and lights, and a per-frame ray-cast composite.

    Built once per (render camera, layout, lights, quality): ``camera`` is the render camera
    (the stage's ``quality.render_camera(...)``; its distortion is ignored, as by Cycles).
    The static renders use ``static_samples`` (default ``max(quality.samples, 64)``: they are
    made once, so they can afford more samples than a per-frame preview) and ``quality.denoise``.
    Per frame: :meth:`set_frame` then :meth:`render`, like :class:`ShadowScene`; or
    :meth:`compose` with visibilities of your own.

    ``indirect``: "bounce" (default) also removes the bounce light the shadowed receivers no longer
    give (:mod:`studio.render.bounce`, :meth:`compose`); "none" is the plain ``full - (1 - V) direct``.
    ``supersample``: n x n sub-pixel shadow rays at the shadow's edges (the pixel centre elsewhere).
    One light may have ``power`` None (scaled per frame like ShadowScene's); several need fixed powers.

    Attributes: ``full`` (H, W, 3) float32, ``direct`` list of (H, W, 3) float32 per light,
    ``hits`` the centre rays' :class:`studio.render.shadow_masks.ReceiverHits`,
    ``build_seconds`` {"cycles", "rays"}.
    """

    def __init__(self, camera: Camera, layout: Layout, lights: list[LightSpec], quality: Quality, *,
                 static_samples: int | None = None, supersample: int = 4, light_samples: int = 16,
                 seed: int = 0, threads: int = 0, texture_size: int = 128, static=None,
                 indirect: str = "bounce"):
        if not lights:
            raise InputError("fast render: at least one light is needed")
        self.camera = pinhole(camera)
        self.layout, self.lights, self.quality = layout, list(lights), quality
        self.supersample, self.light_samples, self.seed = int(supersample), int(light_samples), int(seed)
        self.static_samples = int(static_samples or max(quality.samples, 64))
        t0 = time.perf_counter()
        if static is None:
            static = self.render_static(self.camera, layout, self.lights, self.static_samples,
                                        quality.denoise, seed, threads, texture_size)
        self.full, self.direct = (np.asarray(static[0], np.float32)[..., :3],
                                  [np.asarray(d, np.float32)[..., :3] for d in static[1]])
        # a light without a fixed power is scaled by its distance to a target (lights.py); the
        # static renders are made for the floor's centre, as ShadowScene builds them, and a
        # frame's canonical centre rescales the light as ShadowScene.set_frame does
        self._target = np.array([*layout.floor_center, 0.0])
        self._gain = np.ones(len(self.lights))
        if any(l.power is None for l in self.lights) and len(self.lights) > 1:
            raise InputError("fast render: several lights need fixed powers (a power per light in lights.json)")
        w, h = self.camera.image_size
        if self.full.shape[:2] != (h, w) or len(self.direct) != len(self.lights):
            raise InputError("fast render: the static renders do not match the camera or the lights")
        if indirect not in INDIRECT:
            raise InputError(f"fast render: indirect must be one of {INDIRECT}, got {indirect!r}")
        self.indirect = indirect
        t1 = time.perf_counter()
        self._build_rays()
        self.build_seconds = {"cycles": t1 - t0, "rays": time.perf_counter() - t1}
        self.state: dict = {"frame": None, "textures": {}, "hull": None, "gobo_distance": None}

    # ----- build ------------------------------------------------------------
    @staticmethod
    def render_static(camera, layout, lights, samples, denoise, seed=0, threads=0, texture_size=128):
        """(full (H, W, 4), [direct (H, W, 4) per light]): Cycles renders of the scene without a subject."""
        ss = ShadowScene(pinhole(camera), layout, lights, samples=samples, denoise=denoise, seed=seed,
                         texture_size=texture_size, threads=threads)
        full, _ = ss.render("none")
        return full, ss.render_direct()

    def _build_rays(self) -> None:
        import open3d as o3d

        recvs = receivers(self.layout)
        w, h = self.camera.image_size
        self.hits = cast_receivers(self.camera, recvs)
        occ_scene = o3d.t.geometry.RaycastingScene()
        for r in recvs:
            occ_scene.add_triangles(o3d.core.Tensor(np.asarray(r.vertices, np.float32)),
                                    o3d.core.Tensor(np.asarray(r.faces, np.uint32)))
        subs = [cast_receivers(self.camera, recvs, off)
                for off in subpixel_offsets(self.supersample, self.seed, (h, w))]
        self._rays, self._centre_rays = [], []
        for k, spec in enumerate(self.lights):
            lit_px = self.direct[k].sum(axis=2).ravel() > 0
            self._rays.append(self._light_rays(k, spec, subs, lit_px, occ_scene))
            if self.supersample > 1:  # the pixel centres, for the pixels away from the shadow's edges
                self._centre_rays.append(self._light_rays(k, spec, [self.hits], lit_px, occ_scene))
        self._patch_rays, self._patch_d0, self._gather_rays, self.bounce = [], [], [], None
        if self.indirect == "bounce":
            self._build_bounce(recvs, occ_scene)

    def _light_rays(self, k: int, spec: LightSpec, subs, lit_px, occ_scene) -> "_LightRays":
        """Light ``k``'s shadow rays from the receiver points of the sub-pixel hits ``subs`` to its samples."""
        pix, org, tgt, nrm = [], [], [], []
        for hit in subs:
            idx = np.flatnonzero(hit.valid.ravel() & lit_px)
            p = hit.points.reshape(-1, 3)[idx]
            n = hit.normals.reshape(-1, 3)[idx]
            for t in self._disc_targets(k, spec, p):
                pix.append(idx)
                org.append(p)
                tgt.append(t)
                nrm.append(n)
        pix, org, tgt, nrm = (np.concatenate(x) for x in (pix, org, tgt, nrm))
        org, weight = unshadowed_weights(org, nrm, tgt, occ_scene)
        w, h = self.camera.image_size
        return _LightRays(pix, org, tgt, weight, lit_px, (h, w))

    def _disc_targets(self, k: int, spec: LightSpec, points) -> list[np.ndarray]:
        """Light ``k``'s sample points as seen from each of ``points`` (N, 3) world: one (N, 3) array per
        stratified point on its disc (:func:`light_points`; the centre alone for a point light)."""
        disc = light_points(spec, self.light_samples, self.seed + k)
        if spec.radius <= 0 or len(disc) <= 1:
            return [np.broadcast_to(spec.L, points.shape)]
        axis = np.broadcast_to(self._area_axis(spec), points.shape) if spec.kind == "area" else spec.L - points
        a, b = perpendicular_basis(axis)
        return [spec.L + s[0] * a + s[1] * b for s in disc * spec.radius]

    def _pixel_visibility(self, k: int, ray_vis) -> np.ndarray:
        """(H, W) visibility of light ``k``: from the pixel centres' rays, and from all ``supersample`` x
        ``supersample`` sub-pixel rays where a pixel or a neighbour is partly shadowed (the shadow's
        edges, where the sub-pixel average matters). ``ray_vis(lr, idx)``: the visibility (len(idx),)
        of the rays ``idx`` of ``lr`` (None: all)."""
        import cv2

        h, w = self.full.shape[:2]
        fine = self._rays[k]
        if not self._centre_rays:
            return fine.visibility(ray_vis(fine, None)).reshape(h, w)
        v = self._centre_rays[k].visibility(ray_vis(self._centre_rays[k], None))
        img = v.reshape(h, w)
        k3 = np.ones((3, 3), np.uint8)
        edge = (cv2.dilate((img < 1 - 1e-6).astype(np.uint8), k3) & cv2.dilate((img > 1e-6).astype(np.uint8), k3))
        edge = edge.ravel().astype(bool) & (fine.norm > 0)
        rays = np.flatnonzero(edge[fine.pix])
        if len(rays):
            v[edge] = fine.visibility(ray_vis(fine, rays), rays)[edge]
        return v.reshape(h, w)

    def _build_bounce(self, recvs, occ_scene) -> None:
        """The static form factors, and per light the patches' shadow rays and unshadowed direct light
        (in the direct render's units: ``c_k`` fitted to it, module doc of :mod:`studio.render.bounce`)."""
        # the patches are densest around the subject (the floor centre is its root on the first frame)
        self.bounce = BounceTransfer(self.hits, recvs, occ_scene, self.lights[0].L, seed=self.seed,
                                     center=[*self.layout.floor_center, 0.5])
        b = self.bounce
        rays_per_pixel = self.supersample ** 2
        for k, spec in enumerate(self.lights):
            targets = self._disc_targets(k, spec, b.points)
            tgt = np.concatenate(targets)
            o, weight = unshadowed_weights(np.tile(b.points, (len(targets), 1)),
                                           np.tile(b.normals, (len(targets), 1)), tgt, occ_scene)
            idx = np.tile(np.arange(len(b.points)), len(targets))
            lit = np.bincount(idx, weight, minlength=len(b.points)) > 0
            pr = _LightRays(idx, o, tgt, weight, lit, (len(b.points),))
            self._patch_rays.append(pr)
            per_px = self._rays[k].norm / (rays_per_pixel * len(targets))
            albedo = b.pixel_albedo.reshape(-1, 3)
            direct = self.direct[k].reshape(-1, 3)
            use = per_px > 0
            scale = float(np.sum(direct[use] * albedo[use] * per_px[use, None])
                          / max(np.sum((albedo[use] * per_px[use, None]) ** 2), 1e-20))
            self._patch_d0.append(scale * pr.norm / len(targets))
            self._gather_rays.append(self._gather_light_rays(spec, scale, occ_scene))

    def _gather_light_rays(self, spec: LightSpec, scale: float, occ_scene) -> "_LightRays":
        """Shadow rays from the first bounce's gather hits to the light's centre, weighted by their
        unshadowed direct light per albedo (``scale cos / r^2``, the receivers' own shadows removed)."""
        b = self.bounce
        target = np.broadcast_to(spec.L, b.gather_y.shape)
        org, weight = unshadowed_weights(b.gather_y, b.gather_ny, target, occ_scene)
        return _LightRays(np.arange(len(org)), org, target, scale * weight / b.gather_k, weight > 0, (len(org),))

    def _area_axis(self, spec: LightSpec) -> np.ndarray:
        """An area light's disc normal: toward the floor centre (the static scene's target)."""
        target = np.array([*self.layout.floor_center, 0.0])
        d = target - spec.L
        return d / np.linalg.norm(d)

    # ----- per frame ----------------------------------------------------------
    def set_frame(self, frame: CanonicalFrame | None, textures: dict | None = None, hull=None,
                  lights: list[LightSpec] | None = None, gobo_distance: float | None = None) -> None:
        """What changes per frame (as :meth:`ShadowScene.set_frame`); the lights are baked in and cannot move."""
        if lights is not None and [l.position for l in lights] != [l.position for l in self.lights]:
            raise InputError("fast render: the lights are baked into the static renders and cannot move per frame")
        if textures and frame is None:
            raise InputError("render: a canonical shadow texture needs its canonical frame (g, h)")
        self.state = {"frame": frame, "textures": dict(textures or {}), "hull": hull, "gobo_distance": gobo_distance}
        if frame is not None:
            self._gain = np.array([l.watts(frame.center) / l.watts(self._target) for l in self.lights])

    def render(self, variant: str) -> tuple[np.ndarray, float]:
        """(H, W, 3) float32 linear plate of ``variant`` for the frame set last, and its wall time."""
        t0 = time.perf_counter()
        if variant not in FAST_VARIANTS:
            raise InputError(f"render: variant must be one of {', '.join(FAST_VARIANTS)}, got {variant!r}")
        st = self.state
        if variant == "none":
            vis = patch = [None] * len(self.lights)
        elif variant == "hull":
            if st["hull"] is None:
                raise InputError("render: variant 'hull' needs a hull mesh for this frame")
            vis, patch = self._hull_visibility(*st["hull"])
        else:
            missing = [s.name for s in self.lights if s.name not in st["textures"]]
            if missing:
                raise InputError(f"render: variant {variant!r} has no canonical shadow for light(s) {missing}")
            vis, patch = zip(*[self._gobo_visibility(k, st["frame"], st["textures"][s.name], st["gobo_distance"])
                               for k, s in enumerate(self.lights)])
        img = self.compose(vis, patch)
        return img, time.perf_counter() - t0

    def compose(self, visibilities, bounce_visibilities=None) -> np.ndarray:
        """(H, W, 3) float32: ``full - sum_k (1 - V_k) * direct[k]``, clipped at 0; V_k (H, W) or None (= 1).

        With ``indirect="bounce"`` the light the receivers no longer bounce is subtracted as
        :mod:`studio.render.bounce` computes it from ``bounce_visibilities``: per light None, or the
        visibility of its patch rays (M,) and of its gather rays (R,).
        """
        img = self.full * np.float32(self._gain[0]) if self._gain[0] != 1 else self.full.copy()
        for v, d, g in zip(visibilities, self.direct, self._gain):
            if v is not None:
                img -= (np.float32(g) * (1.0 - np.asarray(v, np.float32)))[..., None] * d
        if self.indirect == "bounce" and bounce_visibilities is not None:
            d0, first = 0.0, 0.0
            for bv, base, gr, g in zip(bounce_visibilities, self._patch_d0, self._gather_rays, self._gain):
                if bv is not None:
                    d0 = d0 + g * base * (1.0 - bv[0])
                    first = first + g * self.bounce.first_bounce(gr.pix, gr.weight, bv[1])
            if np.any(d0) or np.any(first):
                img -= self.bounce.lost(np.broadcast_to(d0, (len(self.bounce.points),)), first)
        return np.maximum(img, 0.0, out=img)

    def hull_visibility(self, vertices, faces) -> list[np.ndarray]:
        """Per light, (H, W) float visibility through the mesh ((V, 3) world, (F, 3) int)."""
        return self._hull_visibility(vertices, faces)[0]

    def _hull_visibility(self, vertices, faces) -> tuple[list, list]:
        """Per light, the pixels' (H, W) and the bounce patches' (M,) visibility (None without patches)."""
        import open3d as o3d

        scene = o3d.t.geometry.RaycastingScene()
        scene.add_triangles(o3d.core.Tensor(np.asarray(vertices, np.float32)),
                            o3d.core.Tensor(np.asarray(faces, np.uint32)))

        v = np.asarray(vertices, np.float32)
        lo, hi = v.min(axis=0) - 1e-3, v.max(axis=0) + 1e-3

        def through(lr, idx=None):
            idx = np.arange(len(lr.pix)) if idx is None else idx
            vis = np.ones(len(idx))
            near = np.flatnonzero(segments_meet_box(lr, lo, hi, idx))  # the only rays the mesh can block
            if len(near):
                rays = o3d.core.Tensor(np.ascontiguousarray(lr.rays[idx[near]]))
                vis[near] = 1.0 - scene.test_occlusions(rays, tnear=0.0, tfar=1.0 - 1e-4).numpy()
            return vis

        pixels = [self._pixel_visibility(k, through) for k in range(len(self.lights))]
        bounce = [(pr.visibility(through(pr)), through(gr)) for pr, gr in zip(self._patch_rays, self._gather_rays)]
        return pixels, bounce or [None] * len(self.lights)

    def gobo_visibility(self, k: int, frame: CanonicalFrame, texture, distance: float | None = None) -> np.ndarray:
        """(H, W) float visibility of light ``k`` through its gobo: ``texture`` (N, N) on ``frame``'s
        plane (uint8 255 or float 1.0 = occluder), the quad at ``distance`` m (default: the stage's)."""
        return self._gobo_visibility(k, frame, texture, distance)[0]

    def _gobo_visibility(self, k: int, frame: CanonicalFrame, texture, distance: float | None = None):
        """(the pixels' (H, W), the bounce patches' (M,) or None) visibility of light ``k`` through its gobo."""
        L = self.lights[k].L
        d = default_gobo_distance(frame, L) if distance is None else float(distance)
        cam = frame.camera(L)
        tex = np.asarray(texture)
        tex = tex.astype(np.float32) / (255.0 if tex.dtype == np.uint8 else 1.0)
        pixels = self._pixel_visibility(k, lambda lr, idx: gobo_ray_visibility(lr, L, cam, d, tex, idx))
        if not self._patch_rays:
            return pixels, None
        pr, gr = self._patch_rays[k], self._gather_rays[k]
        return pixels, (pr.visibility(gobo_ray_visibility(pr, L, cam, d, tex)), gobo_ray_visibility(gr, L, cam, d, tex))


def gobo_ray_visibility(lr: _LightRays, L, cam: Camera, distance: float, tex, idx=None) -> np.ndarray:
    """(R,) float32: the transmission of ``lr``'s shadow rays ``idx`` (None: all) through the gobo of
    canonical camera ``cam`` (at the light ``L`` (3,) world), its quad ``distance`` m from the light,
    texture ``tex`` (N, N) float in [0, 1] (1 = occluder, bilinear)."""
    idx = np.arange(len(lr.pix)) if idx is None else idx
    vis = np.ones(len(idx), np.float32)
    occupied = np.argwhere(tex > 0)
    if not len(occupied):
        return vis
    (r0, c0), (r1, c1) = occupied.min(axis=0) - 1, occupied.max(axis=0) + 1
    corners = cam.rays(np.array([[c0, r0], [c1, r0], [c0, r1], [c1, r1]], float))  # unit directions, world
    fwd = cam.R[2]
    quad = np.asarray(L, float) + corners * (distance / (corners @ fwd))[:, None]  # the occupied part of the quad
    cand = np.flatnonzero(segments_meet_box(lr, quad.min(axis=0) - 1e-3, quad.max(axis=0) + 1e-3, idx))
    o, r = lr.origin32[idx[cand]], lr.ray32[idx[cand]]
    fwd = fwd.astype(np.float32)
    depth_o = o @ fwd - np.float32(L @ fwd)  # the receiver point's depth along the light's axis
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (np.float32(distance) - depth_o) / (r @ fwd)  # where the shadow ray meets the gobo's plane
    hit = np.flatnonzero((depth_o > distance) & (t > 0) & (t < 1))
    x = o[hit] + t[hit, None] * r[hit]
    P = (cam.K @ np.c_[cam.R, cam.t]).astype(np.float32)
    q = x @ P[:, :3].T + P[:, 3]
    uv = q[:, :2] / q[:, 2:3]
    near = (uv[:, 0] > c0) & (uv[:, 0] < c1) & (uv[:, 1] > r0) & (uv[:, 1] < r1)
    vis[cand[hit[near]]] = 1.0 - np.clip(bilinear(tex, uv[near]), 0.0, 1.0)
    return vis


def unshadowed_weights(points, normals, targets, occluders) -> tuple[np.ndarray, np.ndarray]:
    """Shadow rays from receiver ``points`` (N, 3) world (unit ``normals`` (N, 3)) to light ``targets``
    (N, 3): (their origins, lifted ``EPS`` off the surface, and their weights, the unoccluded irradiance
    ``cos / r^2``, zero facing away or where the receivers (``occluders``, an open3d RaycastingScene)
    shadow themselves: no subject can change those rays)."""
    import open3d as o3d

    d = targets - points
    r2 = np.sum(d * d, axis=1)
    cos = np.sum(normals * d, axis=1) / np.sqrt(r2)
    weight = np.where(cos > 0, cos / r2, 0.0)
    org = points + EPS * normals
    rays = np.c_[org, targets - org].astype(np.float32)
    own = occluders.test_occlusions(o3d.core.Tensor(rays), tnear=0.0, tfar=1.0 - 1e-4).numpy()
    weight[own.astype(bool)] = 0.0
    return org, weight


def segments_meet_box(lr: _LightRays, lo, hi, idx=None) -> np.ndarray:
    """(R,) bool: which of ``lr``'s shadow rays ``idx`` (None: all; segments ``origin + t ray``, t in
    [0, 1]) meet the axis-aligned box ``lo``..``hi`` ((3,) world): the slab test, NaN-safe for
    axis-parallel rays."""
    enter, leave = np.float32(-np.inf), np.float32(np.inf)
    o, inv = (lr.origin_rows, lr.inv_ray_rows) if idx is None else (lr.origin_rows[:, idx], lr.inv_ray_rows[:, idx])
    with np.errstate(invalid="ignore"):
        for a in range(3):
            t0 = (np.float32(lo[a]) - o[a]) * inv[a]
            t1 = (np.float32(hi[a]) - o[a]) * inv[a]
            enter = np.fmax(enter, np.fmin(t0, t1))
            leave = np.fmin(leave, np.fmax(t0, t1))
    return (enter <= leave) & (leave >= 0) & (enter <= 1)
