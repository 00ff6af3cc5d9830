"""``studio bench render-fast``: an adapter over :func:`studio.bench.render_fast.run_bench_render_fast`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from studio.cliargs import Command, arg


@dataclass
class BenchRenderFastConfig:
    sequence: Path = arg("the sequence folder", positional=True)
    process: Path = arg("its `studio process` output folder (scene.json, recon/meshes, cnn/)", positional=True)
    out: Path = arg("output JSON", default=Path("bench_render_fast.json"))
    frames: list[int] = arg("frames to measure", default_factory=lambda: [0, 3])
    reference_samples: int = arg("samples of the Cycles reference (denoised)", default=256)
    force: bool = arg("overwrite an existing output", default=False)


def run(cfg: BenchRenderFastConfig) -> dict:
    from studio.bench.render_fast import run_bench_render_fast

    return run_bench_render_fast(cfg.sequence, cfg.process, cfg.out, frames=tuple(cfg.frames),
                                 reference_samples=cfg.reference_samples, force=cfg.force)


COMMANDS = [Command(("bench", "render-fast"), BenchRenderFastConfig, run,
                    help="fast preview renders (static Cycles + ray cast) against a Cycles preview and a reference")]
