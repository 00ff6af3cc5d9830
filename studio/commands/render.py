"""``studio render ...``: Cycles renders of a sequence's shadows (none / hull / canonical / temporal)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Optional

from calib.errors import InputError
from studio.cliargs import Command, arg


@dataclass
class RenderSequenceConfig:
    seq_dir: Path = arg("sequence folder", positional=True)
    out: Path = arg("output folder", short="o")
    cameras: Optional[Path] = arg("calib.json (default: SEQ_DIR/calib.json)", default=None)
    light: Optional[list[float]] = arg("one light position X Y Z (world, metres)", default=None)
    lights: Optional[Path] = arg("lights.json with several lights (see studio.render.lights)", default=None)
    radius: float = arg("light radius in metres for --light (0 = hard shadows)", default=0.0)
    kind: Literal["point", "area"] = arg("light kind for --light", default="point")
    camera: Optional[str] = arg("render camera (default: the first)", default=None)
    canonical: Optional[str] = arg("canonical shadow folder, or 'truth'", default=None)
    temporal: Optional[str] = arg("smoothed canonical shadow folder", default=None)
    hull: Optional[str] = arg("hull mesh folder (000000.ply ...), or 'truth'", default=None)
    variants: list[str] = arg("variants to render", default_factory=lambda: ["none", "hull", "canonical"])
    scene: Optional[Path] = arg("scene.json overriding the default layout", default=None)
    preset: Literal["tiny", "preview", "final"] = arg("quality preset", default="preview")
    width: Optional[int] = arg("override the preset's width in pixels", default=None)
    samples: Optional[int] = arg("override the preset's samples per pixel", default=None)
    denoise: Optional[bool] = arg("override the preset's denoising", default=None)
    multi_light: Literal["superpose", "link"] = arg("several lights: add one render per light, or "
                                                    "shadow-link each gobo to its light", default="superpose")
    frames: Optional[list[int]] = arg("frame indices (default: all)", default=None)
    texture_size: int = arg("canonical texture size N for 'truth'", default=128)
    masks: bool = arg("write scene-space shadow masks and IoU", default=True)
    blend: Optional[Path] = arg("also export the animated scene to this .blend", default=None)
    force: bool = arg("overwrite existing outputs", default=False)


def lights_from(cfg) -> list:
    from studio.render.lights import LightSpec, load_lights

    if (cfg.light is None) == (cfg.lights is None):
        raise InputError("render: give exactly one of --light X Y Z or --lights lights.json")
    if cfg.lights is not None:
        return load_lights(cfg.lights)
    if len(cfg.light) != 3:
        raise InputError(f"--light: expected X Y Z, got {len(cfg.light)} numbers")
    return [LightSpec(position=tuple(cfg.light), name="key", kind=cfg.kind, radius=cfg.radius)]


def run_sequence(cfg: RenderSequenceConfig) -> None:
    from studio.console import info
    from studio.render.presets import quality
    from studio.render.render_sequence import RenderJob, run_job

    job = RenderJob(seq_dir=cfg.seq_dir, out=cfg.out, lights=lights_from(cfg), calib=cfg.cameras,
                    quality=quality(cfg.preset, cfg.width, cfg.samples, cfg.denoise), camera=cfg.camera,
                    canonical=cfg.canonical, temporal=cfg.temporal, hull=cfg.hull, variants=cfg.variants,
                    scene_json=cfg.scene, multi_light=cfg.multi_light, frames=cfg.frames,
                    texture_size=cfg.texture_size, masks=cfg.masks, force=cfg.force)
    summary = run_job(job)
    for v, s in summary["mean_render_seconds"].items():
        info(f"  {v}: {s:.2f} s per frame")
    if cfg.blend is not None:
        _export(cfg, job, summary)


def _export(cfg, job, summary) -> None:
    from studio.render.export import ExportFrame, export_blend
    from studio.render.layout import load_layout, default_layout
    from studio.render.render_sequence import TextureSource, load_hull
    from studio.render.scene import ShadowScene
    from studio.sequence.loader import open_sequence

    seq = open_sequence(job.seq_dir, job.calib)
    camera = job.quality.render_camera(seq.camera(summary["camera"]))
    src = TextureSource(job.canonical or "truth", seq, job.lights, job.texture_size)
    frames = [r["frame"] for r in summary["frames"]]
    exp = []
    for f in frames:
        fr = src.frame(f)
        exp.append(ExportFrame(f, fr, src.textures(f, fr), load_hull(job.hull, seq, f) if job.hull else None))
    layout = default_layout(exp[0].frame.g, exp[0].frame.h, job.lights[0].L, camera.center)
    if job.scene_json:
        layout = load_layout(job.scene_json, layout)
    ss = ShadowScene(camera, layout, job.lights, samples=job.quality.samples, denoise=job.quality.denoise,
                     texture_size=job.texture_size, multi_light=job.multi_light)
    export_blend(cfg.blend, ss, exp, force=cfg.force)


@dataclass
class RenderDemoConfig:
    out: Path = arg("output folder (e.g. docs/render)", positional=True)
    width: int = arg("image width", default=320)
    samples: int = arg("samples per pixel (denoised)", default=32)


def run_demo(cfg: RenderDemoConfig) -> None:
    from studio.render.demo import run_demo as demo

    demo(cfg.out, cfg.width, cfg.samples)


COMMANDS = [
    Command(("render", "sequence"), RenderSequenceConfig, run_sequence,
            help="render a sequence's shadows with Cycles (none / hull / canonical / temporal), composited"),
    Command(("render", "demo"), RenderDemoConfig, run_demo,
            help="stand-in demo: hard vs soft shadows and contact shadows at the feet (docs images)"),
]
