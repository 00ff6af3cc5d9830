"""``studio bench recon`` (carving speed vs open3d) and ``studio bench recon-accuracy`` (hull vs truth):
adapters over :mod:`studio.bench.recon`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from studio.cliargs import Command, arg


@dataclass
class BenchReconConfig:
    out: Path = arg("output JSON (a .png chart is written beside it)", default=Path("docs/bench/recon.json"))
    seq: Path | None = arg("an existing sequence (default: synthesise one with an even ring of 16 cameras)",
                           default=None)
    character: str = arg("character for the synthetic sequence", default="CesiumMan")
    frames: int = arg("frames to time (ours: median over them; open3d: the first, best of 2 up to 128^3)",
                      default=3)
    resolutions: list[int] = arg("R^3-equivalent resolutions", default_factory=lambda: [64, 128, 256])
    cameras: list[int] = arg("camera counts (evenly spaced subsets of the sequence's ring)",
                             default_factory=lambda: [4, 8, 16])
    size: str = arg("image size WxH of the synthetic masks", default="640x480")
    repeats: int = arg("timing repeats per frame (best is kept)", default=3)
    force: bool = arg("overwrite the JSON and chart", default=True)


@dataclass
class BenchAccuracyConfig:
    out: Path = arg("output JSON (a .png chart is written beside it)",
                    default=Path("docs/bench/recon_accuracy.json"))
    characters: list[str] = arg("character[:motion] specs (makehuman:<body>[:motion])", default_factory=lambda: [
        "CesiumMan", "RobotExpressive:Walking", "RobotExpressive:Dance", "makehuman:mh00:cmu_08_05_walk"])
    frames: int = arg("frames per sequence", default=30)
    cameras: list[int] = arg("camera counts (a ring of each, on the same motion)",
                             default_factory=lambda: [4, 8, 16])
    layout: Literal["staggered", "even"] = arg("camera ring layout (see `studio synth sequence --help`)",
                                               default="staggered")
    ring_seeds: list[int] = arg("seeds of the random camera rings (radii, heights, jitter): one ring per "
                                "seed and camera count", default_factory=lambda: [0])
    subvoxel: bool = arg("sub-voxel hull surface (see `studio recon --help`)", default=True)
    resolution: int = arg("R^3-equivalent resolution", default=128)
    lights: int = arg("random lights per frame", default=8)
    size: str = arg("image size WxH of the synthetic masks", default="640x480")
    texture_size: int = arg("canonical shadow size N", default=128)
    seed: int = arg("seed for the lights", default=0)
    keep: Path | None = arg("folder to keep the synthetic sequences in and reuse them from", default=None)
    force: bool = arg("overwrite the JSON and chart", default=True)


def run_bench_recon(cfg: BenchReconConfig) -> dict:
    from studio.bench.recon import run_bench_recon as run

    return run(cfg)


def run_bench_accuracy(cfg: BenchAccuracyConfig) -> dict:
    from studio.bench.recon import run_bench_accuracy as run

    return run(cfg)


COMMANDS = [
    Command(("bench", "recon"), BenchReconConfig, run_bench_recon,
            help="visual hull carving speed and agreement vs open3d carve_silhouette (JSON + chart)"),
    Command(("bench", "recon-accuracy"), BenchAccuracyConfig, run_bench_accuracy,
            help="hull canonical shadows, g and h vs the truth of synthetic sequences (JSON + chart)"),
]
