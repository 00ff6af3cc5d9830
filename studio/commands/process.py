"""``studio process SEQ_DIR --cameras calib.json`` and ``studio demo``."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from studio.cliargs import Command, arg, voxel_resolution
from studio.pipeline.lights import parse_lights


@dataclass
class ProcessConfig:
    seq_dir: Path = arg("the sequence folder (see docs/sequence_format.md)", positional=True)
    cameras: Path | None = arg("calib.json (default: SEQ_DIR/calib.json)", default=None)
    out: Path | None = arg("output folder (default: SEQ_DIR/../<name>_studio)", default=None)
    camera: str | None = arg("the monocular camera (default: the first with RGB frames)", default=None)
    hull_cameras: list[str] | None = arg("the hull's cameras: names, or all-but-mono (default: all)", default=None)
    lights: list[str] | None = arg("point lights: x y z [x y z ...] in the calibration's frame and unit, "
                                   "or a lights.json (default: one key light beside the camera)", default=None,
                                   check=parse_lights)
    units: Literal["m", "dm", "cm", "mm"] | None = arg("the calibration's length unit "
                                                       "(default: calib.json's 'units', else m)", default=None)
    checkpoint: Path | None = arg("CNN checkpoint (default: the shipped weights)", default=None)
    flip_average: bool = arg("horizontal-flip test-time averaging for the CNN (twice its cost)", default=False)
    fallback: Literal["inflated", "none"] = arg("where the mask's shape is unlike the CNN's training masks, use "
                                                "baseline (b)'s inflated silhouette instead (inflated) or the CNN "
                                                "anyway (none)", default="inflated")
    temporal: list[str] = arg("temporal smoothing of the CNN's shadows, each scored: none, ema[:alpha=0.5], "
                              "median[:window=5], flow[:window=5,sigma=1.5] (several may be given)",
                              default_factory=lambda: ["none"])
    resolution: int = arg("voxel grid R (R^3-equivalent) for the hull; 0 derives it from the outputs", default=128,
                          check=voxel_resolution)
    outside: Literal["keep", "carve"] = arg("hull voxels outside a camera's image: keep (that camera "
                                            "cannot tell) or carve", default="keep")
    frames: list[int] | None = arg("only these frame indices (default: all)", default=None)
    render: bool = arg("render the Cycles comparison (none / hull / canonical)", default=True)
    render_mode: Literal["cycles", "fast"] = arg("renders: cycles (a path trace per frame) or fast (the static "
                                                 "scene path-traced once, shadows ray-cast per frame)",
                                                 default="cycles")
    report: bool = arg("write the videos, charts and report.html", default=True)
    sweep: bool = arg("also time and score the hull at other voxel resolutions and camera counts (on 6 "
                      "frames) for the speed-against-accuracy chart", default=False)
    preset: Literal["tiny", "preview", "final"] = arg("render quality preset", default="preview")
    width: int | None = arg("override the preset's render width", default=None)
    samples: int | None = arg("override the preset's samples per pixel", default=None)
    workers: int = arg("processes for the per-frame hulls (0: one per CPU core)", default=0)
    scheduler: str | None = arg("run the per-frame stages on Dask: local[:N] (a local cluster of N processes) "
                                "or a scheduler address such as tcp://host:8786 (docs/cluster.md)", default=None)
    force: bool = arg("start afresh: redo every frame (without it, a rerun into the same folder reuses the "
                      "frames whose inputs did not change)", default=False)


def run_process_command(cfg: ProcessConfig) -> None:
    from studio.pipeline.hull_stage import HullConfig
    from studio.pipeline.lights import parse_lights
    from studio.pipeline.process import ProcessOptions, run_process
    from studio.pipeline.scene import SceneRequest

    seq = Path(cfg.seq_dir)
    out = cfg.out or seq.resolve().parent / f"{seq.resolve().name}_studio"
    request = SceneRequest(seq_dir=seq, cameras=cfg.cameras, camera=cfg.camera, hull_cameras=cfg.hull_cameras,
                           lights=parse_lights(cfg.lights), frames=cfg.frames, units=cfg.units, outside=cfg.outside)
    run_process(ProcessOptions(scene=request, out=Path(out), hull=HullConfig(resolution=cfg.resolution,
                                                                             outside=cfg.outside),
                               checkpoint=cfg.checkpoint, flip_average=cfg.flip_average, fallback=cfg.fallback,
                               temporal=cfg.temporal,
                               render=cfg.render,
                               report=cfg.report, render_mode=cfg.render_mode, sweep=cfg.sweep, preset=cfg.preset,
                               width=cfg.width, samples=cfg.samples, workers=cfg.workers,
                               scheduler=cfg.scheduler, force=cfg.force))


@dataclass
class DemoConfig:
    out: Path = arg("output folder", positional=True, default=Path("studio_demo"))
    character: str = arg("character (CesiumMan, RobotExpressive, makehuman:mh00, ...)", default="CesiumMan")
    frames: int = arg("frames to synthesise", default=48)
    cameras: int = arg("cameras in the ring", default=8)
    size: str = arg("image size WxH of the synthetic cameras", default="320x240")
    preset: Literal["tiny", "preview", "final"] = arg("render quality preset", default="preview")
    render_mode: Literal["cycles", "fast"] = arg("renders: fast (ray-cast shadows over one static Cycles "
                                                 "render) or cycles (a path trace per frame)", default="fast")
    temporal: list[str] = arg("temporal smoothers to run and score",
                              default_factory=lambda: ["median:window=9", "ema:alpha=0.3,offline=true", "flow"])
    force: bool = arg("overwrite an existing demo folder", default=False)


def run_demo(cfg: DemoConfig) -> None:
    import time

    from calib.fileio import check_writable
    from studio.cliargs import parse_size
    from studio.console import info
    from studio.pipeline.process import ProcessOptions, run_process
    from studio.pipeline.scene import SceneRequest
    from studio.synth.characters import make_character
    from studio.synth.ring import RingSpec
    from studio.synth.sequence import SequenceSpec, write_sequence

    t0 = time.perf_counter()
    out = check_writable(cfg.out, cfg.force)
    seq = out / "sequence"
    spec = SequenceSpec(frames=cfg.frames, ring=RingSpec(n=cfg.cameras, image_size=parse_size(cfg.size)))
    info(f"demo: synthesising {cfg.frames} frames of {cfg.character} seen by {cfg.cameras} cameras")
    write_sequence(seq, make_character(cfg.character), spec, force=cfg.force)
    run_process(ProcessOptions(scene=SceneRequest(seq_dir=seq), out=out / "process", preset=cfg.preset,
                               render_mode=cfg.render_mode, temporal=cfg.temporal, sweep=True, force=cfg.force))
    info(f"demo: done in {time.perf_counter() - t0:.0f} s; open {out / 'process' / 'report.html'}")


COMMANDS = [
    Command(("process",), ProcessConfig, run_process_command,
            help="hull baseline + CNN shadows + scores + Cycles renders for one sequence"),
    Command(("demo",), DemoConfig, run_demo,
            help="synthesise a small sequence and process it (the README's first command)"),
]
