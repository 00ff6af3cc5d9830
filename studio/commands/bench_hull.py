"""``studio bench hull-stage``: the hull (recon) stage of ``studio process``, timed piece by piece and end to
end per frame (JSON + chart): an adapter over :mod:`studio.bench.hull_stage`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from studio.cliargs import Command, arg


@dataclass
class BenchHullStageConfig:
    seq_dir: Path = arg("the sequence folder (e.g. the demo's)", positional=True)
    out: Path = arg("output JSON (a .png chart is written beside it)", default=Path("docs/bench/hull_stage.json"))
    repeat: int = arg("passes over the frames (warm = the fastest; end to end: median and min)", default=3)
    resolution: int = arg("R^3-equivalent voxel grid, as `studio process --resolution`", default=128)
    texture_size: int = arg("canonical shadow size N", default=128)
    frames: list[int] | None = arg("frame indices (default: all)", default=None)
    open3d: bool = arg("also time open3d's carve_silhouette on the first frame's grid (a baseline)", default=True)
    force: bool = arg("overwrite the JSON and chart", default=False)


def run_bench_hull_stage(cfg: BenchHullStageConfig) -> dict:
    from studio.bench.hull_stage import run_bench_hull_stage as run

    return run(cfg)


COMMANDS = [
    Command(("bench", "hull-stage"), BenchHullStageConfig, run_bench_hull_stage,
            help="the hull stage's time per frame, piece by piece and end to end, vs the 0.3 s target (JSON + chart)"),
]
