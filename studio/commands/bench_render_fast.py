"""``studio bench render-fast``: an adapter over :func:`studio.render.fast_check.run_fast_check`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from studio.cliargs import Command, arg


@dataclass
class BenchRenderFastConfig:
    sequence: Path = arg("the sequence folder", default=Path("/tmp/base_demo/sequence"))
    process: Path = arg("its `studio process` output folder (recon/meshes, cnn/, scene.json)",
                        default=Path("/tmp/hc_all"))
    out: Path = arg("output JSON", default=Path("docs/render/fast.json"))
    frames: list[int] = arg("frames to measure", default_factory=lambda: [0, 3])
    reference_samples: int = arg("samples of the Cycles reference (denoised)", default=256)


def run(cfg: BenchRenderFastConfig) -> dict:
    from studio.render.fast_check import run_fast_check

    return run_fast_check(cfg.sequence, cfg.process, cfg.out, frames=tuple(cfg.frames),
                          reference_samples=cfg.reference_samples)


COMMANDS = [Command(("bench", "render-fast"), BenchRenderFastConfig, run,
                    help="fast preview renders (static Cycles + ray cast) against a Cycles preview and a reference")]
