"""``studio bench runs``: long sequences through studio process, serial, on local workers and on a Dask
LocalCluster, rerun, interrupted and continued, and scaled (JSON + chart): an adapter over
:mod:`studio.bench.runs`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from studio.cliargs import Command, arg


@dataclass
class BenchRunsConfig:
    seq_dir: Path = arg("the sequence folder", positional=True)
    out: Path = arg("output JSON (a .png chart is written beside it)", default=Path("docs/bench/runs.json"))
    scaling: list[str] = arg("longer sequences to run the same way, for the scaling with the frame count",
                             default_factory=list)
    render_mode: Literal["cycles", "fast"] = arg("as studio process --render-mode", default="fast")
    preset: Literal["tiny", "preview", "final"] = arg("as studio process --preset", default="preview")
    report: bool = arg("write the videos and the report in each run", default=True)
    force: bool = arg("overwrite the JSON and chart", default=False)


def run_bench_runs(cfg: BenchRunsConfig) -> dict:
    from studio.bench.runs import run_bench_runs as run

    return run(cfg)


COMMANDS = [
    Command(("bench", "runs"), BenchRunsConfig, run_bench_runs,
            help="studio process serial, on forked workers and on a Dask LocalCluster; a rerun; an interrupted "
                 "run continued; scaling to longer sequences (JSON + chart)"),
]
