"""``studio bench cnn``: CNN inference speed per frame, and achieved GFLOP/s against the matmul peak.

Timings are wall-clock medians over repeats after warm-up, with ``torch.no_grad``.
The matmul peak is the best of a few square float32 ``torch.mm`` runs on the same
device and thread count, so "fraction of peak" compares like with like.
"""

from __future__ import annotations

import os
import platform
import time
from pathlib import Path

import numpy as np

from calib.errors import InputError
from calib.fileio import check_writable, write_json_atomic
from calib.virtual import CanonicalFrame
from reports.charts import pyplot, save_figure
from studio.canonical.baseline_inflate import inflated_shadow
from studio.canonical.model import ModelConfig, build_model, count_parameters, forward_flops
from studio.console import info, progress


def _sync(device: str):
    import torch

    if device.startswith("cuda"):
        torch.cuda.synchronize()


def matmul_peak(device: str = "cpu", size: int = 2048, repeats: int = 5) -> float:
    """Measured float32 matmul throughput in GFLOP/s (best of ``repeats``)."""
    import torch

    a = torch.randn(size, size, device=device)
    b = torch.randn(size, size, device=device)
    a @ b
    _sync(device)
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        a @ b
        _sync(device)
        best = min(best, time.perf_counter() - t)
    return 2 * size ** 3 / best / 1e9


def time_model(cfg: ModelConfig, batch: int, device: str = "cpu", repeats: int = 10, warmup: int = 2) -> dict:
    """Median ms per batch and per frame of one forward pass of ``cfg`` at ``batch``."""
    import torch

    model = build_model(cfg).to(device).eval()
    x = torch.zeros(batch, cfg.in_channels, cfg.n, cfg.n, device=device)
    times = []
    with torch.no_grad():
        for i in range(warmup + repeats):
            t = time.perf_counter()
            model(x)
            _sync(device)
            if i >= warmup:
                times.append(time.perf_counter() - t)
    ms = float(np.median(times) * 1000)
    flops = forward_flops(cfg) * batch
    return {"n": cfg.n, "batch": batch, "ms_per_batch": ms, "ms_per_frame": ms / batch,
            "gflops_per_frame": flops / batch / 1e9, "achieved_gflops": flops / (ms / 1000) / 1e9}


def default_models() -> dict[str, ModelConfig]:
    """The configurations the benchmark times: ours and the paper layout, dense and separable."""
    return {
        "ours-128": ModelConfig(n=128, n_down=3, latent_kernel=7, skips=True, base_channels=8),
        "ours-128-separable": ModelConfig(n=128, n_down=3, latent_kernel=7, skips=True, base_channels=8,
                                          separable=True),
        "paper-128": ModelConfig.paper(128),
        "ours-256": ModelConfig(n=256, n_down=4, latent_kernel=7, skips=True, base_channels=8),
        "paper-256": ModelConfig.paper(256),
        "paper-256-separable": ModelConfig.paper(256, separable=True),
        "paper-512": ModelConfig.paper(512),  # the paper's own model (timed on a GPU: --sizes 512)
    }


def time_prior(n: int = 128, repeats: int = 10) -> dict:
    """ms per light of baseline (b)'s shadow (the ``prior`` input) for a body-sized mask at N."""
    yy, xx = np.mgrid[:n, :n] / n  # a standing figure: torso ellipse, head disc, two legs
    body = ((xx - 0.5) / 0.12) ** 2 + ((yy - 0.42) / 0.2) ** 2 <= 1
    body |= (xx - 0.5) ** 2 + (yy - 0.16) ** 2 <= 0.06 ** 2
    body |= (np.abs(np.abs(xx - 0.5) - 0.05) < 0.035) & (yy > 0.5) & (yy < 0.88)
    frame = CanonicalFrame(np.zeros(3), 1.75, n=n)
    camera, light = np.array([3.0, 0.0, 2.0]), np.array([0.5, 3.0, 2.5])
    times = []
    for _ in range(repeats + 1):
        t0 = time.perf_counter()
        inflated_shadow(body.astype(np.float32), camera, frame, light)
        times.append(time.perf_counter() - t0)
    return {"n": n, "ms_per_light": float(np.median(times[1:]) * 1000)}


def run_bench(models: dict[str, ModelConfig], batches=(1, 8), device: str = "cpu", repeats: int = 10) -> dict:
    """Time every model at every batch size; returns a JSON-ready dict."""
    peak = matmul_peak(device)
    rows = []
    jobs = [(name, cfg, b) for name, cfg in models.items() for b in batches]
    for name, cfg, b in progress(jobs, total=len(jobs), description="bench cnn"):
        r = time_model(cfg, b, device, repeats)
        r.update({"model": name, "params": count_parameters(build_model(cfg)),
                  "fraction_of_peak": r["achieved_gflops"] / peak, "config": cfg.to_dict()})
        rows.append(r)
    priors = [time_prior(n, repeats) for n in sorted({cfg.n for cfg in models.values()})]
    return {"device": device, "matmul_peak_gflops": peak, "results": rows, "prior_cpu": priors}


def bench_chart(result: dict, path) -> None:
    """Bar chart of ms/frame per model and batch size."""
    plt = pyplot()

    rows = result["results"]
    names = list(dict.fromkeys(r["model"] for r in rows))
    batches = sorted({r["batch"] for r in rows})
    fig, ax = plt.subplots(figsize=(8, 3.5))
    width = 0.8 / len(batches)
    for j, b in enumerate(batches):
        vals = [next((r["ms_per_frame"] for r in rows if r["model"] == n and r["batch"] == b), np.nan)
                for n in names]
        ax.bar(np.arange(len(names)) + j * width, vals, width, label=f"batch {b}")
    ax.set_xticks(np.arange(len(names)) + width * (len(batches) - 1) / 2, names, rotation=20, ha="right")
    ax.set_ylabel("ms / frame")
    ax.set_title(f"CNN inference on {result['device']} (matmul peak {result['matmul_peak_gflops']:.0f} GFLOP/s)")
    ax.legend()
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path, dpi=120)


def run_bench_cnn(out, batches=(1, 8), sizes=(128, 256), device: str = "cpu", threads: int = 2,
                  repeats: int = 10, force: bool = False) -> dict:
    """``studio bench cnn``: time the default models at ``sizes``, write ``out`` (JSON) and a PNG chart
    beside it, and print a summary; returns the JSON-ready dict."""
    import torch

    out = Path(out)
    check_writable(out, force)
    if device.startswith("cuda") and not torch.cuda.is_available():
        raise InputError("--device cuda: no CUDA GPU is available here")
    torch.set_num_threads(max(1, threads))
    models = {k: v for k, v in default_models().items() if v.n in sizes}
    if not models:
        raise InputError(f"--sizes {sizes}: no benchmark models at these sizes (have 128, 256, 512)")
    load_before = os.getloadavg()[0]
    result = run_bench(models, tuple(batches), device, repeats)
    result.update({"threads": threads, "machine": platform.processor() or platform.machine(),
                   "torch": torch.__version__,
                   "load_average_1min": [load_before, os.getloadavg()[0]], "cpu_count": os.cpu_count()})
    write_json_atomic(out, result)
    bench_chart(result, out.with_suffix(".png"))
    info(f"matmul peak {result['matmul_peak_gflops']:.1f} GFLOP/s ({device}, {threads} threads; "
         f"1-min load average {load_before:.1f} -> {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs)")
    for r in result["results"]:
        info(f"{r['model']:>20} batch {r['batch']}: {r['ms_per_frame']:7.2f} ms/frame, "
             f"{r['achieved_gflops']:6.1f} GFLOP/s ({r['fraction_of_peak']:.0%} of peak), {r['params']:,} params")
    for p in result["prior_cpu"]:
        info(f"{'prior (baseline b)':>20} N = {p['n']}: {p['ms_per_light']:7.2f} ms/light on the CPU "
             "(models trained with --prior add this per light)")
    return result
