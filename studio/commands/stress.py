"""``studio stress SEQ_DIR``: how each method degrades under perturbed inputs (:mod:`studio.bench.stress`)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from studio.cliargs import Command, arg, voxel_resolution


@dataclass
class StressConfig:
    seq_dir: Path = arg("the sequence folder (see docs/sequence_format.md)", positional=True)
    cameras: Path | None = arg("calib.json (default: SEQ_DIR/calib.json)", default=None)
    out: Path | None = arg("output folder (default: SEQ_DIR/../<name>_stress)", default=None)
    camera: str | None = arg("the monocular camera (default: the first with RGB frames)", default=None)
    sweeps: list[str] | None = arg("sweeps or groups to run (default: all): erode dilate holes ragged missed_limb "
                                   "rotation_one|all translation_one|all focal_one|all dropout theta elevation "
                                   "distance bend arms bodies; groups: masks calibration light poses", default=None)
    quick: bool = arg("fewer levels, 4 frames and a 64^3 hull: every sweep in a few minutes", default=False)
    frames: int = arg("consecutive frames from the middle of the sequence (0: 4 with --quick, else 12)", default=0)
    resolution: int = arg("hull voxel grid R (0: 64 with --quick, else 128)", default=0, check=voxel_resolution)
    checkpoint: Path | None = arg("CNN checkpoint (default: the shipped weights)", default=None)
    seed: int = arg("seed of the random perturbations", default=0)
    workers: int = arg("processes for the hulls (0: one per CPU core)", default=0)
    force: bool = arg("overwrite an existing output folder", default=False)


def run(cfg: StressConfig) -> dict:
    from studio.bench.stress.run import StressOptions, run_stress

    seq = Path(cfg.seq_dir)
    out = cfg.out or seq.resolve().parent / f"{seq.resolve().name}_stress"
    return run_stress(StressOptions(seq_dir=seq, out=Path(out), cameras=cfg.cameras, camera=cfg.camera,
                                    sweeps=cfg.sweeps, quick=cfg.quick, frames=cfg.frames,
                                    resolution=cfg.resolution, checkpoint=cfg.checkpoint, seed=cfg.seed,
                                    workers=cfg.workers, force=cfg.force))


COMMANDS = [Command(("stress",), StressConfig, run,
                    help="sweep perturbations (masks, calibration, cameras, light, poses) and chart where each method fails")]
