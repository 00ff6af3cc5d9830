"""``studio bench cnn``: inference ms/frame at N = 128 and 256, batch 1 and 8, and GFLOP/s vs the matmul peak;
an adapter over :mod:`studio.bench.cnn`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from studio.cliargs import Command, arg


@dataclass
class BenchCnnConfig:
    out: Path = arg("JSON output (a PNG chart is written beside it)", default=Path("bench_cnn.json"))
    batches: list[int] = arg("batch sizes", default_factory=lambda: [1, 8])
    sizes: list[int] = arg("texture sizes N to time", default_factory=lambda: [128, 256])
    device: str = arg("torch device", default="cpu")
    threads: int = arg("CPU threads for torch", default=2)
    repeats: int = arg("timed repeats per configuration", default=10)
    force: bool = arg("overwrite existing outputs", default=False)


def run(cfg: BenchCnnConfig) -> dict:
    from studio.bench.cnn import run_bench_cnn

    return run_bench_cnn(cfg.out, cfg.batches, cfg.sizes, cfg.device, cfg.threads, cfg.repeats, cfg.force)


COMMANDS = [Command(("bench", "cnn"), BenchCnnConfig, run, help="time CNN inference per frame (CPU or GPU)")]
