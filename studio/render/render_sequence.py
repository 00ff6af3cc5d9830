"""Render a sequence: every frame in every variant, composited, with shadow masks and timings.

Inputs (all optional but the sequence and the lights):

- canonical shadows: a folder ``DIR/<light name>/000000.png`` (or ``DIR/000000.png`` with
  one light), 255 = occluder, on the canonical plane of each frame's g and h; an
  optional ``DIR/frames.json`` ``{"frames": [{"frame": 0, "g": [...], "h": ...}], "pad": 1.3}``
  gives that plane, else the sequence's ``truth/subject.json`` does. ``truth`` instead of
  a folder rasterises the true meshes' canonical shadows (the reference).
- temporal: the same layout with smoothed shadows.
- hull: a folder of ``000000.ply`` world-frame meshes, or ``truth`` for the true meshes.

Outputs in ``out/``: ``<variant>/000000.png`` (the subject composited over the render),
``<variant>/plate/000000.png`` (the render alone), ``masks/<variant>/<light>/000000.png``
(scene-space shadow masks of hull and canonical variants), ``render.json`` (settings,
per-frame render seconds, scene-space IoU of canonical vs hull per light and receiver).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from calib.errors import InputError
from calib.fileio import check_writable, write_image_atomic, write_json_atomic
from calib.virtual import DEFAULT_PAD, CanonicalFrame
from studio.console import info, progress
from studio.render.lights import LightSpec
from studio.render.presets import Quality


@dataclass
class RenderJob:
    seq_dir: Path
    out: Path
    lights: list[LightSpec]
    quality: Quality
    calib: Path | None = None
    camera: str | None = None
    canonical: str | None = None
    temporal: str | None = None
    hull: str | None = None
    variants: list[str] = field(default_factory=lambda: ["none", "hull", "canonical"])
    scene_json: Path | None = None
    multi_light: str = "superpose"
    frames: list[int] | None = None
    texture_size: int = 128
    masks: bool = True
    force: bool = False


class TextureSource:
    """Canonical shadows per frame and light from a folder (module doc) or from the truth meshes."""

    def __init__(self, spec: str, seq, lights: list[LightSpec], n: int):
        self.truth = spec == "truth"
        self.root = None if self.truth else Path(spec)
        self.lights, self.seq, self.n = lights, seq, n
        self.frames_meta, self.pad = {}, DEFAULT_PAD
        if self.truth and (seq.truth is None):
            raise InputError(f"{seq.root}: 'truth' canonical shadows need a truth/ folder")
        if self.root is not None:
            if not self.root.is_dir():
                raise InputError(f"{self.root}: no such canonical shadow folder")
            meta = self.root / "frames.json"
            if meta.is_file():
                data = json.loads(meta.read_text())
                self.pad = float(data.get("pad", DEFAULT_PAD))
                self.frames_meta = {int(e["frame"]): (np.asarray(e["g"], float), float(e["h"]))
                                    for e in data.get("frames", [])}

    def frame(self, f: int) -> CanonicalFrame:
        if f in self.frames_meta:
            g, h = self.frames_meta[f]
        elif self.seq.truth is not None:
            g, h = self.seq.truth.g(f), self.seq.truth.h(f)
        else:
            raise InputError(f"{self.root}: no g and h for frame {f} (no frames.json entry, no truth/)")
        return CanonicalFrame(g, h, n=self.n, pad=self.pad)

    def textures(self, f: int, frame: CanonicalFrame) -> dict[str, np.ndarray]:
        from studio.render.standins import canonical_shadow

        if self.truth:
            v, fc = self.seq.truth.mesh(f)
            return {s.name: canonical_shadow(v, fc, frame, s.L) for s in self.lights}
        return {s.name: self._read(f, s.name) for s in self.lights}

    def _read(self, f: int, light: str) -> np.ndarray:
        import cv2

        path = self.root / light / f"{f:06d}.png"
        if not path.is_file() and len(self.lights) == 1:
            path = self.root / f"{f:06d}.png"
        img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        if img is None:
            raise InputError(f"{path}: missing or unreadable canonical shadow (light {light!r}, frame {f})")
        if img.shape[0] != img.shape[1]:
            raise InputError(f"{path}: a canonical shadow must be square, got {img.shape[1]}x{img.shape[0]}")
        return img


def load_hull(spec: str, seq, f: int):
    """((V, 3) world, (F, 3)) hull mesh of frame ``f`` from a folder of PLYs or the truth."""
    import trimesh

    if spec == "truth":
        if seq.truth is None:
            raise InputError(f"{seq.root}: '--hull truth' needs a truth/ folder")
        return seq.truth.mesh(f)
    path = Path(spec) / f"{f:06d}.ply"
    if not path.is_file():
        raise InputError(f"{path}: no hull mesh for frame {f}")
    try:
        m = trimesh.load(path, force="mesh", process=False)
    except Exception as e:  # trimesh raises many kinds
        raise InputError(f"{path}: unreadable mesh ({e})") from None
    return np.asarray(m.vertices, float), np.asarray(m.faces, np.int64)


def run_job(job: RenderJob) -> dict:
    """Render ``job`` (module doc); returns the summary also written to ``render.json``."""
    from studio.render.layout import default_layout, load_layout
    from studio.render.scene import ShadowScene
    from studio.sequence.loader import open_sequence

    check_writable(job.out / "render.json", job.force)
    seq = open_sequence(job.seq_dir, job.calib)
    name = job.camera or seq.names[0]
    cam_full = seq.camera(name)
    camera = job.quality.render_camera(cam_full)
    frames = job.frames if job.frames else seq.valid_frames
    _check_variants(job)
    sources = {v: TextureSource(getattr(job, v), seq, job.lights, job.texture_size)
               for v in ("canonical", "temporal") if v in job.variants}
    first = next(iter(sources.values()), None)
    frame0 = first.frame(frames[0]) if first else (
        CanonicalFrame(seq.truth.g(frames[0]), seq.truth.h(frames[0])) if seq.truth else None)
    g0, h0 = (frame0.g, frame0.h) if frame0 else (np.zeros(3), 1.75)
    layout = default_layout(g0, h0, job.lights[0].L, camera.center)
    if job.scene_json:
        layout = load_layout(job.scene_json, layout)
    t0 = time.perf_counter()
    ss = ShadowScene(camera, layout, job.lights, samples=job.quality.samples, denoise=job.quality.denoise,
                     texture_size=job.texture_size, multi_light=job.multi_light)
    build_s = time.perf_counter() - t0
    info(f"render: {name} at {camera.width}x{camera.height}, {job.quality.samples} samples, "
         f"{len(frames)} frames x {len(job.variants)} variants, scene built in {build_s:.2f} s")
    records = [_render_frame(job, ss, seq, name, cam_full, camera, sources, f, layout)
               for f in progress(frames, total=len(frames), description="rendering")]
    summary = {"camera": name, "image_size": list(camera.image_size), "quality": vars(job.quality),
               "variants": job.variants, "lights": [vars(l) for l in job.lights],
               "multi_light": job.multi_light, "layout": layout.to_json(), "build_seconds": build_s,
               "frames": records,
               "mean_render_seconds": {v: float(np.mean([r["seconds"][v] for r in records])) for v in job.variants}}
    write_json_atomic(job.out / "render.json", summary)
    return summary


def _check_variants(job: RenderJob) -> None:
    from studio.render.scene import VARIANTS

    for v in job.variants:
        if v not in VARIANTS:
            raise InputError(f"render: unknown variant {v!r} (choose from {', '.join(VARIANTS)})")
        if v in ("canonical", "temporal", "hull") and getattr(job, v) is None:
            raise InputError(f"render: variant {v!r} needs --{v} (a folder, or 'truth')")


def _render_frame(job, ss, seq, name, cam_full, camera, sources, f, layout) -> dict:
    import cv2

    from studio.render.blender_camera import distort_render
    from studio.render.composite import composite
    from studio.render.cycles import to_srgb8

    rec = {"frame": f, "seconds": {}, "update_seconds": 0.0}
    t0 = time.perf_counter()
    hull = load_hull(job.hull, seq, f) if "hull" in job.variants else None
    per_variant = {}
    for v, src in sources.items():
        frame = src.frame(f)
        per_variant[v] = (frame, src.textures(f, frame))
    rec["update_seconds"] = time.perf_counter() - t0
    mask = seq.mask(name, f).astype(np.uint8) * 255
    rgb = seq.image(name, f)
    size = camera.image_size
    if size != cam_full.image_size:
        mask = cv2.resize(mask, size, interpolation=cv2.INTER_AREA)
        rgb = None if rgb is None else cv2.resize(rgb, size, interpolation=cv2.INTER_AREA)
    for v in job.variants:
        frame, tex = per_variant.get(v, (None, None))
        t1 = time.perf_counter()
        ss.set_frame(frame, tex, hull if v == "hull" else None)
        img, seconds = ss.render(v)
        rec["update_seconds"] += time.perf_counter() - t1 - seconds
        rec["seconds"][v] = seconds
        plate = distort_render(img[..., :3], camera)
        write_image_atomic(job.out / v / "plate" / f"{f:06d}.png", to_srgb8(plate), force=True)
        write_image_atomic(job.out / v / f"{f:06d}.png", to_srgb8(composite(plate, mask, rgb)), force=True)
    if job.masks:
        rec["iou"] = _masks(job, camera, layout, f, hull, per_variant)
    return rec


def _masks(job, camera, layout, f, hull, per_variant) -> dict:
    """Write scene-space shadow masks; IoU of each gobo variant against the hull, per light and receiver."""
    from studio.render import shadow_masks as sm
    from studio.render.gobo import gobo_distance
    from studio.render.layout import receivers

    recv = receivers(layout)
    hits = sm.cast_receivers(camera, recv)
    pts = hits.points.reshape(-1, 3)
    out = {}
    for spec in job.lights:
        lit = sm.lit_mask(hits, spec.L, recv)
        masks = {}
        if hull is not None:
            masks["hull"] = sm.mesh_shadow(pts, spec.L, *hull).reshape(lit.shape) & lit
        for v, (frame, tex) in per_variant.items():
            masks[v] = sm.gobo_shadow(pts, spec.L, frame, tex[spec.name],
                                      gobo_distance(frame, spec.L)).reshape(lit.shape) & lit
        for v, m in masks.items():
            write_image_atomic(job.out / "masks" / v / spec.name / f"{f:06d}.png",
                               m.astype(np.uint8) * 255, force=True)
        if "hull" in masks:
            out[spec.name] = {v: {r.name: sm.iou(masks["hull"], m, lit & (hits.rid == r.rid)) for r in recv}
                              for v, m in masks.items() if v != "hull"}
    return out
