"""The render stage: Cycles renders of the monocular camera, every frame in every variant.

Inputs arrive in memory, one :class:`FrameShadows` per frame: the hull mesh and, per gobo
variant ("canonical", "temporal"), the canonical frame and the per-light textures. One
Blender scene is built (floor, walls, bunny, lights; :mod:`studio.render`) and updated per
frame. Outputs in ``out/``: ``<variant>/000000.png`` (the subject composited over the
render), ``<variant>/plate/000000.png`` (the render alone), ``masks/<variant>/<light>/``
(scene-space shadow masks) and ``render.json`` (settings, per-frame seconds, and the
scene-space IoU of each gobo variant against the hull per light and receiver: null for a
receiver that neither shadow touches, and left out of the means).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from calib.errors import InputError
from calib.fileio import write_image_atomic, write_json_atomic
from calib.virtual import CanonicalFrame
from reports.metrics import defined_mean, iou
from studio.console import info, progress
from studio.interrupts import import_quietly, watched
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
        hull: ((V, 3) float, (F, 3) int) or None.
        gobos: variant -> (its canonical frame, light name -> (N, N) uint8 texture, 255 = occluder).
    """

    hull: tuple[np.ndarray, np.ndarray] | None = None
    gobos: dict[str, tuple[CanonicalFrame, dict[str, np.ndarray]]] = field(default_factory=dict)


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
        v = first.hull[0]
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
                     on_frame=None) -> dict:
    """Render every frame of ``shadows`` (module docstring); returns the summary written to render.json.

    ``on_frame(f, images)``, if given, receives each frame's composites (variant -> (H, W, 3) uint8),
    e.g. for the videos.
    """
    check_render(scene, cfg)
    frames = sorted(shadows)
    if not frames:
        raise InputError(f"render: no frame to render in {scene.seq.root}")
    for name in ("bpy", "open3d") if cfg.masks or cfg.mode == "fast" else ("bpy",):
        import_quietly(name)  # 1-2 s each; an interrupt inside either breaks it (studio.interrupts)
    with watched():  # Blender swallows a KeyboardInterrupt raised inside it (studio.interrupts)
        return _render_frames(scene, cfg, shadows, frames, out, on_frame)


def _render_frames(scene: Scene, cfg: RenderConfig, shadows: dict[int, FrameShadows], frames: list[int],
                   out: Path, on_frame) -> dict:
    """The body of :func:`run_render_stage`: build the renderer, render and write every frame."""
    t0 = time.perf_counter()
    ss = build_shadow_scene(scene, cfg, shadows[frames[0]], cfg.mode)
    camera, layout = cfg.quality.render_camera(scene.seq.rig[scene.mono]), ss.layout
    build_s = time.perf_counter() - t0
    info(f"render ({cfg.mode}): {scene.mono} at {camera.width}x{camera.height}, {cfg.quality.samples} samples, "
         f"{len(frames)} frames x {len(cfg.variants)} variants, scene built in {build_s:.2f} s")
    masks = SceneMasks(scene, camera, layout) if cfg.masks else None
    records = []
    for f in progress(frames, total=len(frames), description="rendering"):
        rec, images = _render_frame(scene, cfg, ss, camera, f, shadows[f], out)
        if masks is not None:
            rec.update(masks.frame(f, shadows[f], out))
        if on_frame is not None:
            on_frame(f, images)
        records.append(rec)
    summary = {"camera": scene.mono, "mode": cfg.mode, "image_size": list(camera.image_size),
               "quality": vars(cfg.quality),
               "variants": cfg.variants, "lights": [vars(s) for s in scene.lights],
               "multi_light": cfg.multi_light, "layout": layout.to_json(), "build_seconds": build_s,
               "frames": records,
               "mean_render_seconds": {v: float(np.mean([r["seconds"][v] for r in records])) for v in cfg.variants},
               "mean_iou": nested_means(records, "iou"), "mean_scene_temporal": nested_means(records, "scene")}
    write_json_atomic(out / "render.json", summary)
    return summary


def _render_frame(scene, cfg, ss, camera, f: int, shadows: FrameShadows, out: Path) -> tuple[dict, dict]:
    """Render and write every variant of frame ``f``: (its record, variant -> (H, W, 3) uint8 composite)."""
    import cv2

    rec, images = {"frame": f, "seconds": {}, "update_seconds": 0.0}, {}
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
        ss.set_frame(frame, tex, shadows.hull if v == "hull" else None)
        img, seconds = ss.render(v)
        rec["update_seconds"] += time.perf_counter() - t1 - seconds
        rec["seconds"][v] = seconds
        plate = distort_render(img[..., :3], camera)
        images[v] = to_srgb8(composite(plate, mask, rgb))
        write_image_atomic(out / v / "plate" / f"{f:06d}.png", to_srgb8(plate), force=True)
        write_image_atomic(out / v / f"{f:06d}.png", images[v], force=True)
    return rec, images


class SceneMasks:
    """Scene-space shadow masks per frame (ray cast in the render camera), and their metrics.

    The receivers and the lit masks are static, so they are cast once. Per frame and light:
    each caster's mask on the lit receivers (written to ``masks/<variant>/<light>/``), the IoU of
    each gobo variant against the hull's per receiver, and, against the previous frame, each
    mask's flicker (1 - IoU) and its temporal error against the hull's change.
    """

    def __init__(self, scene: Scene, camera, layout):
        self.scene, self.recv = scene, receivers(layout)
        self.hits = sm.cast_receivers(camera, self.recv)
        self.pts = self.hits.points.reshape(-1, 3)
        self.lit = {s.name: sm.lit_mask(self.hits, s.L, self.recv) for s in scene.lights}
        self.prev: dict[str, dict[str, np.ndarray]] | None = None

    def _casters(self, spec, shadows: FrameShadows) -> dict[str, np.ndarray]:
        lit = self.lit[spec.name]
        masks = {}
        if shadows.hull is not None:
            masks["hull"] = sm.mesh_shadow(self.pts, spec.L, *shadows.hull).reshape(lit.shape) & lit
        for v, (frame, tex) in shadows.gobos.items():
            masks[v] = sm.gobo_shadow(self.pts, spec.L, frame, tex[spec.name],
                                      gobo_distance(frame, spec.L)).reshape(lit.shape) & lit
        return masks

    def frame(self, f: int, shadows: FrameShadows, out: Path) -> dict:
        """``{"iou": light -> variant -> receiver -> IoU, "scene": light -> caster -> {flicker, temporal_err}}``."""
        rec = {"iou": {}, "scene": {}}
        now = {}
        for spec in self.scene.lights:
            lit, masks = self.lit[spec.name], self._casters(spec, shadows)
            now[spec.name] = masks
            for v, m in masks.items():
                write_image_atomic(out / "masks" / v / spec.name / f"{f:06d}.png", m.astype(np.uint8) * 255,
                                   force=True)
            if "hull" in masks:
                rec["iou"][spec.name] = {v: {r.name: float(iou(m, masks["hull"], where=lit & (self.hits.rid == r.rid)))
                                             for r in self.recv} for v, m in masks.items() if v != "hull"}
            if self.prev is not None:
                rec["scene"][spec.name] = self._temporal(self.prev[spec.name], masks, lit)
        self.prev = now
        return rec

    @staticmethod
    def _temporal(before: dict, masks: dict, lit) -> dict:
        out = {}
        for v, m in masks.items():
            if v not in before:
                continue
            entry = {"flicker": 1.0 - float(iou(m, before[v], where=lit))}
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
