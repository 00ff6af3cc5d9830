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
from reports.metrics import iou
from studio.console import info, progress
from studio.pipeline.scene import Scene
from studio.render import shadow_masks as sm
from studio.render.blender_camera import blender_intrinsics, distort_render
from studio.render.composite import composite
from studio.render.cycles import to_srgb8
from studio.render.gobo import gobo_distance
from studio.render.layout import default_layout, load_layout, receivers
from studio.render.presets import Quality
from studio.render.scene import VARIANTS, ShadowScene

GOBO_VARIANTS = ("canonical", "temporal")


@dataclass
class RenderConfig:
    """Attributes: quality preset; variants (none / hull / canonical / temporal); an optional
    scene.json layout; multi_light "superpose" or "link"; masks: write scene-space masks and IoU."""

    quality: Quality
    variants: list[str] = field(default_factory=lambda: ["none", "hull", "canonical"])
    scene_json: Path | None = None
    multi_light: str = "superpose"
    masks: bool = True
    texture_size: int = 128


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
    for v in cfg.variants:
        if v not in VARIANTS:
            raise InputError(f"render: unknown variant {v!r} (choose from {', '.join(VARIANTS)})")
    blender_intrinsics(cfg.quality.render_camera(scene.seq.rig[scene.mono]))


def _layout(scene: Scene, cfg: RenderConfig, first: FrameShadows, camera):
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


def build_shadow_scene(scene: Scene, cfg: RenderConfig, first: FrameShadows):
    """The Blender scene (:class:`studio.render.scene.ShadowScene`) of the render camera, the layout
    around ``first`` frame's subject, and the scene's lights."""

    camera = cfg.quality.render_camera(scene.seq.rig[scene.mono])
    layout = _layout(scene, cfg, first, camera)
    return ShadowScene(camera, layout, scene.lights, samples=cfg.quality.samples, denoise=cfg.quality.denoise,
                       texture_size=cfg.texture_size, multi_light=cfg.multi_light)


def run_render_stage(scene: Scene, cfg: RenderConfig, shadows: dict[int, FrameShadows], out: Path) -> dict:
    """Render every frame of ``shadows`` (module docstring); returns the summary written to render.json."""
    check_render(scene, cfg)
    frames = sorted(shadows)
    if not frames:
        raise InputError(f"render: no frame to render in {scene.seq.root}")
    t0 = time.perf_counter()
    ss = build_shadow_scene(scene, cfg, shadows[frames[0]])
    camera, layout = ss.camera, ss.layout
    build_s = time.perf_counter() - t0
    info(f"render: {scene.mono} at {camera.width}x{camera.height}, {cfg.quality.samples} samples, "
         f"{len(frames)} frames x {len(cfg.variants)} variants, scene built in {build_s:.2f} s")
    records = [_render_frame(scene, cfg, ss, camera, layout, f, shadows[f], out)
               for f in progress(frames, total=len(frames), description="rendering")]
    summary = {"camera": scene.mono, "image_size": list(camera.image_size), "quality": vars(cfg.quality),
               "variants": cfg.variants, "lights": [vars(s) for s in scene.lights],
               "multi_light": cfg.multi_light, "layout": layout.to_json(), "build_seconds": build_s,
               "frames": records,
               "mean_render_seconds": {v: float(np.mean([r["seconds"][v] for r in records])) for v in cfg.variants},
               "mean_iou": _mean_iou(records)}
    write_json_atomic(out / "render.json", summary)
    return summary


def _render_frame(scene, cfg, ss, camera, layout, f: int, shadows: FrameShadows, out: Path) -> dict:
    import cv2


    rec = {"frame": f, "seconds": {}, "update_seconds": 0.0}
    mask = scene.seq.mask(scene.mono, f).astype(np.uint8) * 255
    rgb = scene.seq.image(scene.mono, f)
    if camera.image_size != scene.seq.rig[scene.mono].image_size:
        mask = cv2.resize(mask, camera.image_size, interpolation=cv2.INTER_AREA)
        rgb = None if rgb is None else cv2.resize(rgb, camera.image_size, interpolation=cv2.INTER_AREA)
    for v in cfg.variants:
        if v in GOBO_VARIANTS and v not in shadows.gobos:
            raise InputError(f"render: frame {f} has no {v!r} shadow")
        frame, tex = shadows.gobos.get(v, (None, None))
        t1 = time.perf_counter()
        ss.set_frame(frame, tex, shadows.hull if v == "hull" else None)
        img, seconds = ss.render(v)
        rec["update_seconds"] += time.perf_counter() - t1 - seconds
        rec["seconds"][v] = seconds
        plate = distort_render(img[..., :3], camera)
        write_image_atomic(out / v / "plate" / f"{f:06d}.png", to_srgb8(plate), force=True)
        write_image_atomic(out / v / f"{f:06d}.png", to_srgb8(composite(plate, mask, rgb)), force=True)
    if cfg.masks:
        rec["iou"] = _masks(scene, camera, layout, f, shadows, out)
    return rec


def _masks(scene: Scene, camera, layout, f: int, shadows: FrameShadows, out: Path) -> dict:
    """Write scene-space shadow masks; IoU of each gobo variant against the hull, per light and receiver."""
    recv = receivers(layout)
    hits = sm.cast_receivers(camera, recv)
    pts = hits.points.reshape(-1, 3)
    res = {}
    for spec in scene.lights:
        lit = sm.lit_mask(hits, spec.L, recv)
        masks = {}
        if shadows.hull is not None:
            masks["hull"] = sm.mesh_shadow(pts, spec.L, *shadows.hull).reshape(lit.shape) & lit
        for v, (frame, tex) in shadows.gobos.items():
            masks[v] = sm.gobo_shadow(pts, spec.L, frame, tex[spec.name],
                                      gobo_distance(frame, spec.L)).reshape(lit.shape) & lit
        for v, m in masks.items():
            write_image_atomic(out / "masks" / v / spec.name / f"{f:06d}.png", m.astype(np.uint8) * 255, force=True)
        if "hull" in masks:
            res[spec.name] = {v: {r.name: float(iou(m, masks["hull"], where=lit & (hits.rid == r.rid)))
                                  for r in recv} for v, m in masks.items() if v != "hull"}
    return res


def _mean_iou(records) -> dict:
    """light -> variant -> receiver -> mean IoU over the frames where it is defined (None if never)."""
    acc: dict = {}
    for r in records:
        for light, by_variant in r.get("iou", {}).items():
            for v, by_recv in by_variant.items():
                for recv, value in by_recv.items():
                    acc.setdefault(light, {}).setdefault(v, {}).setdefault(recv, []).append(value)
    return {l: {v: {rc: (float(np.nanmean(x)) if np.isfinite(x).any() else None)
                    for rc, x in ((rc, np.asarray(x, float)) for rc, x in d.items())}
                for v, d in by_v.items()} for l, by_v in acc.items()}
