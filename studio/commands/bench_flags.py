"""``studio bench flags SEQ ...``: the failure flags' precision and recall on synthetic sequences, JSON +
chart: an adapter over :mod:`studio.bench.flags`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from studio.cliargs import Command, arg, voxel_resolution


@dataclass
class BenchFlagsConfig:
    sequences: list[Path] = arg("synthetic sequence folders (with truth/)", positional=True)
    out: Path = arg("output JSON (a .png chart is written beside it)", default=Path("bench_flags.json"))
    work: Path = arg("where the studio process runs go (a rerun continues them)", default=Path("bench_flags_runs"))
    resolution: int = arg("the hull's voxel grid R", default=128, check=voxel_resolution)
    force: bool = arg("overwrite the JSON and chart (the runs in --work are continued, never redone)", default=False)


def run(cfg: BenchFlagsConfig) -> dict:
    from studio.bench.flags import run_bench_flags

    return run_bench_flags(cfg.sequences, cfg.out, cfg.work, cfg.resolution, cfg.force)


COMMANDS = [Command(("bench", "flags"), BenchFlagsConfig, run,
                    help="how well studio process's failure flags catch IoU < 0.5 frames (JSON + chart)")]
