"""``studio process SEQ_DIR --cameras calib.json`` and ``studio demo``."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from calib.errors import InputError
from studio.cliargs import Command, arg


@dataclass
class ProcessConfig:
    seq_dir: Path = arg("the sequence folder (see docs/sequence_format.md)", positional=True)
    cameras: Path | None = arg("calib.json (default: SEQ_DIR/calib.json)", default=None)
    out: Path | None = arg("output folder (default: SEQ_DIR/../<name>_studio)", default=None)
    camera: str | None = arg("the monocular camera (default: the first with RGB frames)", default=None)
    lights: list[float] | None = arg("point lights x y z [x y z ...] in metres, world "
                                     "(default: one key light beside the camera)", default=None)
    checkpoint: Path | None = arg("CNN checkpoint (default: the shipped weights)", default=None)
    resolution: int = arg("voxel grid R (R^3-equivalent) for the hull", default=128)
    frames: list[int] | None = arg("only these frame indices (default: all)", default=None)
    render: bool = arg("render the Cycles comparison (none / hull / canonical)", default=True)
    preset: Literal["tiny", "preview", "final"] = arg("render quality preset", default="preview")
    width: int | None = arg("override the preset's render width", default=None)
    samples: int | None = arg("override the preset's samples per pixel", default=None)
    force: bool = arg("overwrite an existing output folder", default=False)


def _lights(values):
    import numpy as np

    if not values:
        return None
    if len(values) % 3:
        raise InputError(f"--lights: needs x y z triples, got {len(values)} numbers")
    return np.asarray(values, float).reshape(-1, 3)


def run_process_command(cfg: ProcessConfig) -> None:
    from studio.pipeline.process import ProcessOptions, run_process

    seq = Path(cfg.seq_dir)
    out = cfg.out or seq.resolve().parent / f"{seq.resolve().name}_studio"
    run_process(ProcessOptions(seq_dir=seq, out=Path(out), cameras=cfg.cameras, camera=cfg.camera,
                               lights=_lights(cfg.lights), checkpoint=cfg.checkpoint,
                               resolution=cfg.resolution, frames=cfg.frames, render=cfg.render,
                               preset=cfg.preset, width=cfg.width, samples=cfg.samples, force=cfg.force))


@dataclass
class DemoConfig:
    out: Path = arg("output folder", positional=True, default=Path("studio_demo"))
    character: str = arg("character (CesiumMan, RobotExpressive, makehuman:mh00, ...)", default="CesiumMan")
    frames: int = arg("frames to synthesise", default=6)
    cameras: int = arg("cameras in the ring", default=8)
    size: str = arg("image size WxH of the synthetic cameras", default="320x240")
    preset: Literal["tiny", "preview", "final"] = arg("render quality preset", default="preview")
    force: bool = arg("overwrite an existing demo folder", default=False)


def run_demo(cfg: DemoConfig) -> None:
    from calib.fileio import check_writable
    from studio.commands.synth import SynthSequenceConfig, run_sequence as run_synth_sequence
    from studio.console import info
    from studio.pipeline.process import ProcessOptions, run_process

    out = check_writable(cfg.out, cfg.force)
    seq = out / "sequence"
    info(f"demo: synthesising {cfg.frames} frames of {cfg.character} seen by {cfg.cameras} cameras")
    run_synth_sequence(SynthSequenceConfig(out=seq, character=cfg.character, frames=cfg.frames,
                                           cameras=cfg.cameras, size=cfg.size, force=cfg.force))
    run_process(ProcessOptions(seq_dir=seq, out=out / "process", preset=cfg.preset, force=cfg.force))
    info(f"demo: renders in {out / 'process' / 'render'}, scores in {out / 'process' / 'scores.json'}")


COMMANDS = [
    Command(("process",), ProcessConfig, run_process_command,
            help="hull baseline + CNN shadows + scores + Cycles renders for one sequence"),
    Command(("demo",), DemoConfig, run_demo,
            help="synthesise a small sequence and process it (the README's first command)"),
]
