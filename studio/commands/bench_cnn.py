"""``studio bench cnn``: inference ms/frame at N = 128 and 256, batch 1 and 8, and GFLOP/s vs the matmul peak."""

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


def run(cfg: BenchCnnConfig) -> None:
    import os
    import platform

    import torch

    from calib.errors import InputError
    from calib.fileio import check_writable, write_json_atomic
    from studio.bench.cnn import bench_chart, default_models, run_bench
    from studio.console import info

    check_writable(cfg.out, cfg.force)
    if cfg.device.startswith("cuda") and not torch.cuda.is_available():
        raise InputError("--device cuda: no CUDA GPU is available here")
    torch.set_num_threads(max(1, cfg.threads))
    models = {k: v for k, v in default_models().items() if v.n in cfg.sizes}
    if not models:
        raise InputError(f"--sizes {cfg.sizes}: no benchmark models at these sizes (have 128, 256, 512)")
    load_before = os.getloadavg()[0]
    result = run_bench(models, tuple(cfg.batches), cfg.device, cfg.repeats)
    result.update({"threads": cfg.threads, "machine": platform.processor() or platform.machine(),
                   "torch": torch.__version__,
                   "load_average_1min": [load_before, os.getloadavg()[0]], "cpu_count": os.cpu_count()})
    write_json_atomic(cfg.out, result)
    bench_chart(result, cfg.out.with_suffix(".png"))
    info(f"matmul peak {result['matmul_peak_gflops']:.1f} GFLOP/s ({cfg.device}, {cfg.threads} threads; "
         f"1-min load average {load_before:.1f} -> {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs)")
    for r in result["results"]:
        info(f"{r['model']:>20} batch {r['batch']}: {r['ms_per_frame']:7.2f} ms/frame, "
             f"{r['achieved_gflops']:6.1f} GFLOP/s ({r['fraction_of_peak']:.0%} of peak), {r['params']:,} params")
    for p in result["prior_cpu"]:
        info(f"{'prior (baseline b)':>20} N = {p['n']}: {p['ms_per_light']:7.2f} ms/light on the CPU "
             "(models trained with --prior add this per light)")


COMMANDS = [Command(("bench", "cnn"), BenchCnnConfig, run, help="time CNN inference per frame (CPU or GPU)")]
