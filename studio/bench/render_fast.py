"""``studio bench render-fast``: the fast renders against a Cycles preview and a many-sample reference,
on the outputs of a ``studio process`` run (docs/render/fast.md).

The scene is rebuilt from the sequence as ``studio process`` builds it (:mod:`studio.pipeline.scene`),
with the run's lights from its ``scene.json``; the hull meshes and the CNN's textures are read back
by :mod:`studio.pipeline.stage_files`; :func:`studio.render.fast_check.compare_fast_to_cycles` times
and scores.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from calib.errors import InputError
from calib.fileio import check_writable, write_json_atomic
from studio.console import info
from studio.pipeline.render_stage import FrameShadows, RenderConfig, scene_layout
from studio.pipeline.scene import SceneRequest, build_scene
from studio.pipeline.stage_files import CanonicalFolder, read_hull
from studio.render.fast_check import compare_fast_to_cycles
from studio.render.lights import LightSpec
from studio.render.presets import quality


def process_casters(seq_dir, process_dir, frames, width: int = 320):
    """(render camera, layout, lights, casters, masks) of ``frames`` of a ``studio process`` run, internal
    world: casters frame -> {"hull": (V, F), "canonical": (frame, {light: texture})}; masks frame -> (H, W)
    uint8 at the render camera's size."""
    process_dir = Path(process_dir)
    try:
        run = json.loads((process_dir / "scene.json").read_text())
    except (OSError, ValueError) as e:
        raise InputError(f"{process_dir / 'scene.json'}: not a studio process output ({e})") from None
    lights = [LightSpec(position=tuple(l["position_user"]), name=l["name"], kind=l.get("kind", "point"),
                        radius=float(l.get("radius", 0.0))) for l in run["lights"]]  # as the run was given them
    scene = build_scene(SceneRequest(seq_dir=Path(seq_dir), camera=run["mono"], frames=list(frames), lights=lights))
    cfg = RenderConfig(quality("preview", width=width))
    camera = cfg.quality.render_camera(scene.seq.rig[scene.mono])
    cnn = CanonicalFolder(str(process_dir / "cnn"), scene, 128)
    casters, masks = {}, {}
    for f in frames:
        casters[f] = {"hull": read_hull(str(process_dir / "recon" / "meshes"), scene, f),
                      "canonical": (cnn.frame(f), cnn.textures(f))}
        mask = scene.seq.mask(scene.mono, f).astype(np.uint8) * 255
        masks[f] = cv2.resize(mask, camera.image_size, interpolation=cv2.INTER_AREA)
    first = casters[frames[0]]
    layout = scene_layout(scene, cfg, FrameShadows(first["hull"], {"canonical": first["canonical"]}), camera)
    return camera, layout, scene.lights, casters, masks


def run_bench_render_fast(seq_dir, process_dir, out, frames=(0, 3), reference_samples: int = 256,
                          force: bool = False) -> dict:
    """Measure (module docstring) and write ``out`` (JSON); refuses to overwrite it without ``force``."""
    check_writable(out, force)
    camera, layout, lights, casters, masks = process_casters(seq_dir, process_dir, list(frames))
    res = compare_fast_to_cycles(camera, layout, lights, casters, masks, reference_samples=reference_samples)
    res["sequence"], res["process"] = str(seq_dir), str(process_dir)
    write_json_atomic(out, res)
    for v, by in res["mean"].items():
        info(f"{v}: " + ", ".join(f"{k} {m['seconds']:.3f} s, {m['psnr_linear']:.1f} dB" for k, m in by.items()))
    return res
