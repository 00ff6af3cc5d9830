"""The render stage: Cycles renders of the monocular camera, every frame in every variant.

Inputs arrive in memory, one :class:`FrameShadows` per frame: the hull mesh and, per gobo
variant ("canonical", "temporal"), the canonical frame and the per-light textures. One
Blender scene is built (floor, walls, bunny, lights; :mod:`studio.render`) and updated per
frame. Outputs in ``out/``: ``<variant>/000000.png`` (the subject composited over the
render), ``<variant>/plate/000000.png`` (the render alone), ``masks/<variant>/<light>/``
(scene-space shadow masks) and ``render.json`` (settings, per-frame seconds, and the
scene-space IoU of each gobo variant against the hull per light and receiver: null for a
receiver that neither shadow touches, and left out of the means).

With a :class:`studio.pipeline.resume.FrameCache`, a frame whose inputs (:func:`frame_digest`:
the renderer's set-up, the frame's hull and gobo textures, the plate's mask and RGB, the
code) are an earlier record's is not rendered again, and no renderer is built when no frame
needs one. The masks' flicker between frames is computed from the written mask PNGs, for
computed and reused frames alike.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from contextlib import nullcontext
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from calib.errors import InputError
from calib.fileio import write_image_atomic, write_json_atomic
from calib.virtual import CanonicalFrame
from reports.metrics import defined_mean, iou
from studio.console import info, progress
from studio.interrupts import import_quietly, watched
from studio.pipeline.parallel import drop_per_process, per_process
from studio.pipeline.pool import FramePool
from studio.pipeline.resume import STAGE_CODE, Digest, FrameCache, code_digest, digest_of_file
from studio.pipeline.scene import Scene
from studio.render import shadow_masks as sm
from studio.render.blender_camera import blender_intrinsics, distort_render
from studio.render.composite import composite
from studio.render.cycles import to_srgb8
from studio.render.fast import FastRenderer
from studio.render.gobo import gobo_distance
from studio.render.layout import default_layout, load_layout, receivers
from studio.render.presets import Quality
from studio.render.scene import VARIANTS, ShadowScene
from studio.sequence.imagefile import read_image
from temporal.flicker import temporal_error

GOBO_VARIANTS = ("canonical", "temporal")


@dataclass
class RenderConfig:
    """Attributes: quality preset; variants (none / hull / canonical / temporal); an optional
    scene.json layout; multi_light "superpose" or "link"; masks: write scene-space masks and IoU;
    mode: "cycles" (a path trace per frame and variant) or "fast" (the static scene path-traced
    once, then a ray cast per frame: :mod:`studio.render.fast`)."""

    quality: Quality
    variants: list[str] = field(default_factory=lambda: ["none", "hull", "canonical"])
    scene_json: Path | None = None
    multi_light: str = "superpose"
    masks: bool = True
    texture_size: int = 128
    mode: str = "cycles"


@dataclass(eq=False)
class FrameShadows:
    """One frame's casters, internal world.

    Attributes:
        hull: ((V, 3) float, (F, 3) int), a function that reads them (so that a sequence's meshes
            are not all in memory at once), or None.
        gobos: variant -> (its canonical frame, light name -> (N, N) uint8 texture, 255 = occluder).
        hull_digest: what the hull mesh is a function of (its frame's hull digest), so that a
            render's digest need not read the mesh; "" digests the mesh itself.
    """

    hull: tuple[np.ndarray, np.ndarray] | Callable[[], tuple[np.ndarray, np.ndarray]] | None = None
    gobos: dict[str, tuple[CanonicalFrame, dict[str, np.ndarray]]] = field(default_factory=dict)
    hull_digest: str = ""

    def hull_mesh(self) -> tuple[np.ndarray, np.ndarray] | None:
        """((V, 3) float, internal world; (F, 3) int), or None."""
        return self.hull() if callable(self.hull) else self.hull


def check_render(scene: Scene, cfg: RenderConfig) -> None:
    """Refuse what the renderer cannot do before any stage runs (e.g. a skewed lens)."""
    if scene.mono is None:
        raise InputError("render: no camera to render from")
    if not scene.lights:
        raise InputError("render: at least one light is needed")
    if cfg.mode not in ("cycles", "fast"):
        raise InputError(f"render: mode must be cycles or fast, got {cfg.mode!r}")
    if cfg.mode == "fast" and len(scene.lights) > 1 and any(s.power is None for s in scene.lights):
        raise InputError("render: --render-mode fast with several lights needs a fixed power per light "
                         "(give \"power\" in lights.json)")
    for v in cfg.variants:
        if v not in VARIANTS:
            raise InputError(f"render: unknown variant {v!r} (choose from {', '.join(VARIANTS)})")
    blender_intrinsics(cfg.quality.render_camera(scene.seq.rig[scene.mono]))


def scene_layout(scene: Scene, cfg: RenderConfig, first: FrameShadows, camera):
    """The default layout around the first frame's subject (its gobo frame, else its hull), or scene.json's."""
    frame = next(iter(first.gobos.values()))[0] if first.gobos else None
    if frame is not None:
        g, h = frame.g, frame.h
    elif first.hull is not None:
        v = first.hull_mesh()[0]
        g, h = np.array([*v[:, :2].mean(axis=0), 0.0]), float(v[:, 2].max())
    else:
        g, h = np.zeros(3), 1.75
    layout = default_layout(g, h, scene.lights[0].L, camera.center)
    return load_layout(cfg.scene_json, layout) if cfg.scene_json else layout


def build_shadow_scene(scene: Scene, cfg: RenderConfig, first: FrameShadows, mode: str = "cycles"):
    """The renderer of the render camera, with the layout around ``first`` frame's subject and the
    scene's lights: a Blender scene (:class:`studio.render.scene.ShadowScene`), or for ``fast`` a
    :class:`studio.render.fast.FastRenderer` (same ``set_frame`` / ``render``)."""
    camera = cfg.quality.render_camera(scene.seq.rig[scene.mono])
    layout = scene_layout(scene, cfg, first, camera)
    if mode == "fast":
        return FastRenderer(camera, layout, scene.lights, cfg.quality, texture_size=cfg.texture_size)
    return ShadowScene(camera, layout, scene.lights, samples=cfg.quality.samples, denoise=cfg.quality.denoise,
                       texture_size=cfg.texture_size, multi_light=cfg.multi_light)


def run_render_stage(scene: Scene, cfg: RenderConfig, shadows: dict[int, FrameShadows], out: Path,
                     cache: FrameCache | None = None, pool: FramePool | None = None) -> dict:
    """Render every frame of ``shadows`` (module docstring); returns the summary written to render.json.

    ``cache``: reuse the matching records of an earlier run.
    ``pool`` with a cluster: the frames render there, each worker building its renderer once.
    """
    check_render(scene, cfg)
    frames = sorted(shadows)
    if not frames:
        raise InputError(f"render: no frame to render in {scene.seq.root}")
    camera = cfg.quality.render_camera(scene.seq.rig[scene.mono])
    layout = scene_layout(scene, cfg, shadows[frames[0]], camera)
    setup = setup_digest(scene, cfg, camera, layout)
    records, todo, digests = {}, [], {}
    for f in frames:
        digests[f] = frame_digest(scene, setup, f, shadows[f]) if cache is not None else ""
        rec = cache.get(f, digests[f]) if cache is not None else None
        if rec is None:
            todo.append(f)
        else:
            records[f] = rec
    build_s = 0.0
    if todo:
        info(f"render ({cfg.mode}): {scene.mono} at {camera.width}x{camera.height}, {cfg.quality.samples} samples, "
             f"{len(todo)} frames x {len(cfg.variants)} variants")
        build_s = _render_frames(scene, cfg, shadows, todo, out, records, digests, cache, pool or FramePool(1),
                                 setup.hex())
        info(f"render: scene built in {build_s:.2f} s")
    _scene_temporal(scene, cfg, frames, records, out)
    records = [records[f] for f in frames]
    summary = {"camera": scene.mono, "mode": cfg.mode, "image_size": list(camera.image_size),
               "quality": vars(cfg.quality),
               "variants": cfg.variants, "lights": [vars(s) for s in scene.lights],
               "multi_light": cfg.multi_light, "layout": layout.to_json(), "build_seconds": build_s,
               "frames": records,
               "mean_render_seconds": {v: float(np.mean([r["seconds"][v] for r in records])) for v in cfg.variants},
               "mean_iou": nested_means(records, "iou"), "mean_scene_temporal": nested_means(records, "scene")}
    write_json_atomic(out / "render.json", summary)
    return summary


def setup_digest(scene: Scene, cfg: RenderConfig, camera, layout) -> Digest:
    """A digest of what every frame's render depends on alike: the code, the settings, the render
    camera, the layout and the lights."""
    d = Digest().add(code_digest(*STAGE_CODE["render"]), cfg, camera, layout.to_json(), scene.lights)
    if cfg.scene_json is not None:
        d.add(digest_of_file(cfg.scene_json))
    return d


def frame_digest(scene: Scene, setup: Digest, f: int, shadows: FrameShadows) -> str:
    """The digest of everything frame ``f``'s renders depend on: ``setup``, its casters and its plate."""
    d = Digest().add(setup.hex(), shadows.hull_digest or shadows.hull_mesh(),
                     {v: (frame.to_dict(), tex) for v, (frame, tex) in shadows.gobos.items()},
                     scene.seq.mask(scene.mono, f), scene.seq.image(scene.mono, f))
    return d.hex()


def _render_frames(scene: Scene, cfg: RenderConfig, shadows: dict[int, FrameShadows], frames: list[int],
                   out: Path, records: dict, digests: dict, cache: FrameCache | None, pool: FramePool,
                   key: str) -> float:
    """Render and write ``frames`` (their records into ``records``), here or on ``pool``'s cluster;
    returns the longest renderer build, in seconds.

    Fast renders stay here even with a cluster: their set-up path-traces the static scene (tens
    of seconds, which every worker would repeat), and then a frame is a ray cast of 80 ms.
    """
    first = shadows[min(shadows)]  # the layout is placed around the sequence's first frame
    build_s = 0.0
    local = pool.client is None or cfg.mode == "fast"
    if local:
        for name in ("bpy", "open3d") if cfg.masks or cfg.mode == "fast" else ("bpy",):
            import_quietly(name)  # 1-2 s each; an interrupt inside either breaks it (studio.interrupts)
        done = ((f, _render_task(f, scene, cfg, first, shadows[f], out, key)) for f in frames)
    else:
        done = pool.map(_render_task_of, frames, (scene, cfg, first, {f: shadows[f] for f in frames}, out, key))
    try:
        with watched() if local else nullcontext():  # Blender swallows a KeyboardInterrupt (studio.interrupts)
            for f, (rec, files, built_s) in progress(done, total=len(frames), description="rendering"):
                build_s = max(build_s, built_s)
                records[f] = rec
                if cache is not None:
                    cache.put(f, digests[f], rec, files)
    finally:
        drop_per_process("renderer")
    return build_s


@dataclass(eq=False)
class _Renderer:
    """What a process builds once to render many frames: the renderer and the scene-space masks."""

    ss: object
    camera: object
    masks: "SceneMasks | None"
    build_s: float
    new: bool = True


def _renderer(scene: Scene, cfg: RenderConfig, first: FrameShadows) -> _Renderer:
    t0 = time.perf_counter()
    ss = build_shadow_scene(scene, cfg, first, cfg.mode)
    camera = cfg.quality.render_camera(scene.seq.rig[scene.mono])
    masks = SceneMasks(scene, camera, ss.layout) if cfg.masks else None
    return _Renderer(ss, camera, masks, time.perf_counter() - t0)


def _render_task(f: int, scene: Scene, cfg: RenderConfig, first: FrameShadows, shadows: FrameShadows,
                 out: Path, key: str) -> tuple[dict, list[Path], float]:
    """Render and write frame ``f`` with this process's renderer for set-up ``key`` (built on its first
    frame): (the frame's record, its files, the seconds the build took if it was built now, else 0)."""
    r = per_process("renderer", key, lambda: _renderer(scene, cfg, first))
    built_s, r.new = (r.build_s if r.new else 0.0), False
    rec, files = _render_frame(scene, cfg, r.ss, r.camera, f, shadows, out)
    if r.masks is not None:
        rec["iou"], mask_files = r.masks.frame(f, shadows, out)
        files += mask_files
    return rec, files, built_s


def _render_task_of(f: int, scene: Scene, cfg: RenderConfig, first: FrameShadows, shadows: dict, out: Path,
                    key: str):
    """:func:`_render_task` on a cluster worker, which is sent every frame's casters once."""
    return _render_task(f, scene, cfg, first, shadows[f], out, key)


def _scene_temporal(scene: Scene, cfg: RenderConfig, frames: list[int], records: dict, out: Path) -> None:
    """In frame order, the masks' flicker and temporal error against the previous frame into each
    frame's record (``"scene"``), from the written mask PNGs."""
    import cv2

    if not cfg.masks:
        return
    prev = None
    for f in frames:
        now = {s.name: {v: read_image(p, cv2.IMREAD_GRAYSCALE) > 127 for v in cfg.variants
                        if (p := out / "masks" / v / s.name / f"{f:06d}.png").is_file()} for s in scene.lights}
        records[f]["scene"] = {} if prev is None else {
            name: SceneMasks.temporal(prev[name], now[name]) for name in now}
        prev = now


def _render_frame(scene, cfg, ss, camera, f: int, shadows: FrameShadows, out: Path) -> tuple[dict, list[Path]]:
    """Render and write every variant of frame ``f``: (its record, the files written)."""
    import cv2

    rec, files = {"frame": f, "seconds": {}, "update_seconds": 0.0}, []
    mask = scene.seq.mask(scene.mono, f).astype(np.uint8) * 255
    rgb = scene.seq.image(scene.mono, f)
    if camera.image_size != scene.seq.rig[scene.mono].image_size:
        mask = cv2.resize(mask, camera.image_size, interpolation=cv2.INTER_AREA)
        rgb = None if rgb is None else cv2.resize(rgb, camera.image_size, interpolation=cv2.INTER_AREA)
    anchor = next(iter(shadows.gobos.values()))[0] if shadows.gobos else None  # places the lights alike
    for v in cfg.variants:
        if v in GOBO_VARIANTS and v not in shadows.gobos:
            raise InputError(f"render: frame {f} has no {v!r} shadow")
        frame, tex = shadows.gobos.get(v, (anchor, None))
        t1 = time.perf_counter()
        ss.set_frame(frame, tex, shadows.hull_mesh() if v == "hull" else None)
        img, seconds = ss.render(v)
        rec["update_seconds"] += time.perf_counter() - t1 - seconds
        rec["seconds"][v] = seconds
        plate = distort_render(img[..., :3], camera)
        files += [write_image_atomic(out / v / "plate" / f"{f:06d}.png", to_srgb8(plate), force=True),
                  write_image_atomic(out / v / f"{f:06d}.png", to_srgb8(composite(plate, mask, rgb)), force=True)]
    return rec, files


class SceneMasks:
    """Scene-space shadow masks per frame (ray cast in the render camera), and their metrics.

    The receivers and the lit masks are static, so they are cast once. Per frame and light:
    each caster's mask on the lit receivers (written to ``masks/<variant>/<light>/``) and the IoU
    of each gobo variant against the hull's per receiver (:meth:`frame`); against the previous
    frame, each mask's flicker (1 - IoU) and its temporal error against the hull's change
    (:meth:`temporal`, from the masks alone: they lie within the lit receivers).
    """

    def __init__(self, scene: Scene, camera, layout):
        self.scene, self.recv = scene, receivers(layout)
        self.hits = sm.cast_receivers(camera, self.recv)
        self.pts = self.hits.points.reshape(-1, 3)
        self.lit = {s.name: sm.lit_mask(self.hits, s.L, self.recv) for s in scene.lights}

    def _casters(self, spec, shadows: FrameShadows) -> dict[str, np.ndarray]:
        lit = self.lit[spec.name]
        masks = {}
        if shadows.hull is not None:
            masks["hull"] = sm.mesh_shadow(self.pts, spec.L, *shadows.hull_mesh()).reshape(lit.shape) & lit
        for v, (frame, tex) in shadows.gobos.items():
            masks[v] = sm.gobo_shadow(self.pts, spec.L, frame, tex[spec.name],
                                      gobo_distance(frame, spec.L)).reshape(lit.shape) & lit
        return masks

    def frame(self, f: int, shadows: FrameShadows, out: Path) -> tuple[dict, list[Path]]:
        """(light -> variant -> receiver -> IoU against the hull, the mask files written)."""
        ious, files = {}, []
        for spec in self.scene.lights:
            lit, masks = self.lit[spec.name], self._casters(spec, shadows)
            for v, m in masks.items():
                files.append(write_image_atomic(out / "masks" / v / spec.name / f"{f:06d}.png",
                                                m.astype(np.uint8) * 255, force=True))
            if "hull" in masks:
                ious[spec.name] = {v: {r.name: float(iou(m, masks["hull"], where=lit & (self.hits.rid == r.rid)))
                                       for r in self.recv} for v, m in masks.items() if v != "hull"}
        return ious, files

    @staticmethod
    def temporal(before: dict, masks: dict) -> dict:
        """caster -> {flicker, temporal_err} of ``masks`` (caster -> (H, W) bool, within the lit
        receivers) against the previous frame's ``before``."""
        out = {}
        for v, m in masks.items():
            if v not in before:
                continue
            entry = {"flicker": 1.0 - float(iou(m, before[v]))}
            if "hull" in masks and "hull" in before and v != "hull":
                entry["temporal_err"] = float(temporal_error(np.stack([before[v], m]),
                                                             np.stack([before["hull"], masks["hull"]]))[0])
            out[v] = entry
        return out


def nested_means(records, field: str) -> dict:
    """light -> variant -> key -> the mean of ``record[field][light][variant][key]`` over the records
    where it is defined (None where it never is: e.g. an IoU over a receiver no shadow touches)."""
    acc: dict = {}
    for r in records:
        for light, by_variant in r.get(field, {}).items():
            for v, d in by_variant.items():
                for k, x in d.items():
                    acc.setdefault(light, {}).setdefault(v, {}).setdefault(k, []).append(x)
    def mean(x):
        m = defined_mean(x)
        return None if m != m else m

    return {l: {v: {k: mean(x) for k, x in d.items()} for v, d in by_v.items()} for l, by_v in acc.items()}
