"""``studio render ...``: Cycles renders of a sequence's shadows (none / hull / canonical / temporal).

``render sequence`` is a thin adapter: it builds the scene as ``studio process`` does, reads
the shadows given as folders (:mod:`studio.pipeline.stage_files`) and hands them to
:mod:`studio.pipeline.render_stage`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Optional

from studio.cliargs import Command, arg


@dataclass
class RenderSequenceConfig:
    seq_dir: Path = arg("sequence folder", positional=True)
    out: Path = arg("output folder", short="o")
    cameras: Optional[Path] = arg("calib.json (default: SEQ_DIR/calib.json)", default=None)
    lights: Optional[list[str]] = arg("lights: x y z [x y z ...] in the calibration's frame and unit, "
                                      "or a lights.json (see studio.render.lights)", default=None)
    radius: float = arg("light radius for x y z lights, in the calibration's unit (0 = hard shadows)", default=0.0)
    kind: Literal["point", "area"] = arg("light kind for x y z lights", default="point")
    units: Optional[Literal["m", "dm", "cm", "mm"]] = arg("the calibration's length unit "
                                                          "(default: calib.json's 'units', else m)", default=None)
    camera: Optional[str] = arg("render camera (default: the first with RGB frames)", default=None)
    canonical: Optional[str] = arg("canonical shadow folder (studio process's cnn/), or 'truth'", default=None)
    temporal: Optional[str] = arg("smoothed canonical shadow folder", default=None)
    hull: Optional[str] = arg("hull mesh folder (000000.ply ...), or 'truth'", default=None)
    variants: list[str] = arg("variants to render", default_factory=lambda: ["none", "hull", "canonical"])
    scene: Optional[Path] = arg("scene.json overriding the default layout", default=None)
    preset: Literal["tiny", "preview", "final"] = arg("quality preset", default="preview")
    width: Optional[int] = arg("override the preset's width in pixels", default=None)
    samples: Optional[int] = arg("override the preset's samples per pixel", default=None)
    denoise: Optional[bool] = arg("override the preset's denoising", default=None)
    render_mode: Literal["cycles", "fast"] = arg("cycles (a path trace per frame) or fast (the static scene "
                                                 "path-traced once, shadows ray-cast per frame)", default="cycles")
    multi_light: Literal["superpose", "link"] = arg("several lights: add one render per light, or "
                                                    "shadow-link each gobo to its light", default="superpose")
    frames: Optional[list[int]] = arg("frame indices (default: all)", default=None)
    texture_size: int = arg("canonical texture size N for 'truth'", default=128)
    masks: bool = arg("write scene-space shadow masks and IoU", default=True)
    blend: Optional[Path] = arg("also export the animated scene to this .blend", default=None)
    force: bool = arg("overwrite existing outputs", default=False)


def run_sequence(cfg: RenderSequenceConfig) -> None:
    from calib.errors import InputError
    from studio.console import info
    from studio.pipeline.lights import parse_lights
    from studio.pipeline.render_stage import RenderConfig, run_render_stage
    from studio.pipeline.run_folder import RunFolder
    from studio.pipeline.scene import SceneRequest, build_scene
    from studio.render.presets import quality

    lights = parse_lights(cfg.lights, cfg.radius, cfg.kind)
    if not lights:
        raise InputError("render: give --lights x y z or --lights lights.json")
    folder = RunFolder(cfg.out, cfg.force)  # checked now; complete or marked incomplete at the end
    render = RenderConfig(quality(cfg.preset, cfg.width, cfg.samples, cfg.denoise), variants=cfg.variants,
                          scene_json=cfg.scene, multi_light=cfg.multi_light, masks=cfg.masks,
                          texture_size=cfg.texture_size, mode=cfg.render_mode)
    scene = build_scene(SceneRequest(seq_dir=cfg.seq_dir, cameras=cfg.cameras, camera=cfg.camera, lights=lights,
                                     frames=cfg.frames, units=cfg.units))
    shadows = _shadows(cfg, scene, render)
    with folder as out:
        summary = run_render_stage(scene, render, shadows, out)
    for v, s in summary["mean_render_seconds"].items():
        info(f"  {v}: {s:.2f} s per frame")
    if cfg.blend is not None:
        _export(cfg, scene, render, shadows)


def _shadows(cfg, scene, render) -> dict:
    """frame -> FrameShadows read from the folders (or truth) that the variants need."""
    from calib.errors import InputError
    from studio.pipeline.render_stage import FrameShadows
    from studio.pipeline.stage_files import CanonicalFolder, read_hull

    for v in ("canonical", "temporal", "hull"):
        if v in render.variants and getattr(cfg, v) is None:
            raise InputError(f"render: variant {v!r} needs --{v} (a folder, or 'truth')")
    sources = {v: CanonicalFolder(getattr(cfg, v), scene, render.texture_size)
               for v in ("canonical", "temporal") if v in render.variants}
    out = {}
    for f in scene.frames:
        hull = read_hull(cfg.hull, scene, f) if "hull" in render.variants else None
        out[f] = FrameShadows(hull, {v: (src.frame(f), src.textures(f)) for v, src in sources.items()})
    return out


def _export(cfg, scene, render, shadows) -> None:
    from studio.pipeline.render_stage import build_shadow_scene
    from studio.render.export import ExportFrame, export_blend

    frames = sorted(shadows)
    exp = []
    for f in frames:
        frame, tex = next(iter(shadows[f].gobos.values()), (None, {}))
        exp.append(ExportFrame(f, frame, tex, shadows[f].hull))
    ss = build_shadow_scene(scene, render, shadows[frames[0]])
    export_blend(cfg.blend, ss, exp, force=cfg.force)


@dataclass
class RenderDemoConfig:
    out: Path = arg("output folder (e.g. docs/render)", positional=True)
    width: int = arg("image width", default=320)
    samples: int = arg("samples per pixel (denoised)", default=32)


def run_demo(cfg: RenderDemoConfig) -> None:
    from studio.bench.render_demo import run_demo as demo

    demo(cfg.out, cfg.width, cfg.samples)


COMMANDS = [
    Command(("render", "sequence"), RenderSequenceConfig, run_sequence,
            help="render a sequence's shadows with Cycles (none / hull / canonical / temporal), composited"),
    Command(("render", "demo"), RenderDemoConfig, run_demo,
            help="stand-in demo: hard vs soft shadows and contact shadows at the feet (docs images)"),
]
