"""``studio adapt SEQ_DIR --out adapted.pt``: fine-tune the CNN on a performer's own multi-camera take
(an adapter over :mod:`studio.pipeline.adapt`)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from calib.errors import InputError
from studio.cliargs import Command, arg


def parse_frames(text: str) -> tuple[int, int | None]:
    """``"A:B"`` -> (A, B): frames A .. B-1; either end may be left out (``":48"``, ``"10:"``, B None)."""
    a, sep, b = text.partition(":")
    try:
        lo, hi = int(a) if a.strip() else 0, int(b) if b.strip() else None
    except ValueError:
        lo, hi = -1, None
    if not sep or lo < 0 or (hi is not None and hi <= lo):
        raise InputError(f"--frames: {text!r} is not A:B with 0 <= A < B (e.g. 0:48)")
    return lo, hi


@dataclass
class AdaptConfig:
    seq_dir: Path = arg("the performer's multi-camera take (see docs/sequence_format.md)", positional=True)
    out: Path = arg("the adapted checkpoint to write (.pt)", default=Path("adapted.pt"))
    cameras: Path | None = arg("calib.json (default: SEQ_DIR/calib.json)", default=None)
    inputs: list[str] | None = arg("cameras whose masks are inputs (default: all)", default=None)
    checkpoint: Path | None = arg("the checkpoint to start from (default: the shipped weights)", default=None)
    minutes: float = arg("time budget in minutes, data included (training stops after the epoch that "
                         "passes it, or earlier when the held-out frames stop improving)", default=8.0)
    frames: str | None = arg("frames A:B of the take (default: all)", default=None, check=parse_frames)
    lights: int = arg("random App. C lights per camera and frame", default=6)
    resolution: int = arg("the hull's voxel grid R", default=96)
    lr: float = arg("learning rate", default=5e-5)
    threads: int = arg("CPU threads for torch", default=2)
    workers: int = arg("processes for the hulls (0: one per CPU core)", default=0)
    seed: int = arg("seed of the lights and the training order", default=0)
    force: bool = arg("overwrite an existing checkpoint", default=False)


def run(cfg: AdaptConfig):
    from studio.pipeline.adapt import AdaptOptions, run_adapt

    frames = None
    if cfg.frames is not None:
        from studio.sequence import open_sequence

        lo, hi = parse_frames(cfg.frames)
        frames = [f for f in open_sequence(cfg.seq_dir, cfg.cameras).frames if f >= lo and (hi is None or f < hi)]
        if not frames:
            raise InputError(f"--frames {cfg.frames}: no frame of {cfg.seq_dir} in that range")
    if cfg.minutes <= 0 or cfg.lights < 1:
        raise InputError("--minutes must be > 0 and --lights >= 1")
    return run_adapt(AdaptOptions(seq_dir=cfg.seq_dir, out=cfg.out, cameras=cfg.cameras, inputs=cfg.inputs,
                                  checkpoint=cfg.checkpoint, minutes=cfg.minutes, frames=frames, lights=cfg.lights,
                                  resolution=cfg.resolution, lr=cfg.lr, seed=cfg.seed, workers=cfg.workers,
                                  threads=cfg.threads, force=cfg.force))


COMMANDS = [Command(("adapt",), AdaptConfig, run,
                    help="fine-tune the CNN on a performer's own multi-camera take (targets: the hull's shadows)")]
