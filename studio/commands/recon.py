"""``studio recon SEQ_DIR --out DIR``: per-frame visual hull meshes, subject root and height, hull shadows.

A thin adapter over :mod:`studio.pipeline.hull_stage` (its docstring lists the outputs),
with the scene built as ``studio process`` builds it (:mod:`studio.pipeline.scene`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from studio.cliargs import Command, arg, voxel_resolution
from studio.pipeline.lights import parse_lights


@dataclass
class ReconConfig:
    seq_dir: Path = arg("the sequence folder", positional=True)
    out: Path = arg("output folder")
    cameras: Path | None = arg("calib.json (default: SEQ_DIR/calib.json)", default=None)
    use: list[str] | None = arg("only these cameras (default: all)", default=None)
    frames: list[int] | None = arg("only these frame indices (default: all)", default=None)
    resolution: int = arg("R for an R^3-equivalent voxel grid; 0 derives the voxel from the outputs", default=128,
                          check=voxel_resolution)
    texture_size: int = arg("canonical shadow size N (texels per side)", default=128)
    pad: float = arg("canonical texture side / subject height", default=1.3)
    lights: list[str] | None = arg("point lights for hull shadows: x y z [x y z ...] in the calibration's "
                                   "frame and unit, or a lights.json", default=None, check=parse_lights)
    units: Literal["m", "dm", "cm", "mm"] | None = arg("the calibration's length unit "
                                                       "(default: calib.json's 'units', else m)", default=None)
    outside: Literal["keep", "carve"] = arg("voxels outside a camera's image: keep (that camera cannot tell) "
                                            "or carve", default="keep")
    sample: Literal["center", "corners"] = arg("voxel test: centre point, or conservative box (open3d's rule)",
                                               default="center")
    smooth: int = arg("Taubin smoothing iterations", default=10)
    subvoxel: bool = arg("place the surface inside the boundary voxels by the silhouettes' distances "
                         "(off: halfway between voxel centres)", default=True)
    decimate: bool = arg("decimate meshes to the triangle budget the outputs need", default=True)
    workers: int = arg("processes for the per-frame hulls (0: one per CPU core)", default=0)
    force: bool = arg("overwrite an existing output folder", default=False)


def run_recon(cfg: ReconConfig) -> None:
    from calib.fileio import write_json_atomic
    from studio.console import info
    from studio.pipeline.hull_stage import HullConfig, run_hull_stage
    from studio.pipeline.lights import parse_lights
    from studio.pipeline.run_folder import RunFolder
    from studio.pipeline.scene import SceneRequest, build_scene

    folder = RunFolder(cfg.out, cfg.force)  # checked now; complete or marked incomplete at the end
    scene = build_scene(SceneRequest(seq_dir=cfg.seq_dir, cameras=cfg.cameras, hull_cameras=cfg.use,
                                     lights=parse_lights(cfg.lights) or [], frames=cfg.frames, units=cfg.units,
                                     outside=cfg.outside, needs_mono=False, only=cfg.use))
    hull = HullConfig(resolution=cfg.resolution, texture_size=cfg.texture_size, pad=cfg.pad, outside=cfg.outside,
                      sample=cfg.sample, smooth=cfg.smooth, subvoxel=cfg.subvoxel, decimate=cfg.decimate)
    with folder as out:
        write_json_atomic(out / "scene.json", scene.to_dict())
        folder.done("scene")
        result = run_hull_stage(scene, hull, out, cfg.workers)
    info(f"wrote {len(result.frames)} hull(s) to {folder.out}")


COMMANDS = [Command(("recon",), ReconConfig, run_recon,
                    help="visual hull per frame: PLY meshes, subject root and height, hull canonical shadows")]
