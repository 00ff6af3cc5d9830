"""``studio bench temporal-limits``: the temporal smoothers against their bounds (a perfect predictor
and a whole-sequence median), JSON + chart: an adapter over :mod:`studio.bench.temporal_limits`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from studio.cliargs import Command, arg


@dataclass
class BenchTemporalLimitsConfig:
    seq_dir: Path = arg("a synthetic sequence folder (with truth/)", positional=True)
    out: Path = arg("output JSON (a .png chart is written beside it)", default=Path("bench_temporal_limits.json"))
    temporal: list[str] = arg("the smoothers to compare (as studio process --temporal)",
                              default_factory=lambda: ["median:window=5", "median:window=9",
                                                       "ema:alpha=0.3,offline=true", "flow"])
    checkpoint: Path | None = arg("CNN checkpoint (default: the shipped weights)", default=None)
    frames: list[int] | None = arg("frame indices (default: all)", default=None)
    resolution: int = arg("the hull's voxel grid R (as studio process --resolution)", default=128)
    force: bool = arg("overwrite the JSON and chart", default=False)


def run_bench_temporal_limits(cfg: BenchTemporalLimitsConfig) -> dict:
    from studio.bench.temporal_limits import run_bench_temporal_limits as run

    return run(cfg)


COMMANDS = [
    Command(("bench", "temporal-limits"), BenchTemporalLimitsConfig, run_bench_temporal_limits,
            help="how far temporal smoothing can cut the CNN's temporal error: the smoothers beside a "
                 "perfect predictor and a whole-sequence median (JSON + chart)"),
]
