"""``studio bench render``: an adapter over :mod:`studio.bench.render`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from studio.cliargs import Command, arg


@dataclass
class BenchRenderConfig:
    out: Path = arg("output JSON (a .png chart is written beside it)", default=Path("bench_render.json"))
    frames: int = arg("frames per measurement", default=3)
    width: int = arg("render width (preview: 320)", default=320)
    samples: int = arg("samples per pixel (preview: 16)", default=16)
    force: bool = arg("overwrite existing outputs", default=False)


def run(cfg: BenchRenderConfig) -> dict:
    from studio.bench.render import run_bench_render

    return run_bench_render(cfg)


COMMANDS = [Command(("bench", "render"), BenchRenderConfig, run,
                    help="time preview renders, per-frame updates vs rebuilds, superposition vs shadow linking")]
