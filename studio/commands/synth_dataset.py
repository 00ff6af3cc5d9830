"""``studio synth dataset OUT --n N``: training data for the canonical CNN (MakeHuman bodies, BVH motions);
an adapter over :mod:`studio.synth.dataset`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from studio.cliargs import Command, arg


@dataclass
class SynthDatasetConfig:
    out: Path = arg("output dataset folder", positional=True)
    n: int = arg("number of training entries", default=20000)
    n_test: int = arg("number of held-out test entries (unseen bodies and motions); -1 = n / 10", default=-1)
    size: int = arg("canonical texture size N", default=128)
    image_size: list[int] = arg("camera image size W H", default_factory=lambda: [320, 240])
    pad: float = arg("canonical texture side / subject height", default=1.3)
    shard_size: int = arg("entries per shard file", default=512)
    seed: int = arg("random seed (every shard is reproducible from it)", default=0)
    test_bodies: list[str] = arg("body ids held out for the test split (default: every 5th body)",
                                 default_factory=list)
    test_motions: list[str] = arg("motions held out for the test split",
                                  default_factory=lambda: ["cmu_16_27_fastwalk_turn", "cmu_35_01_walk"])
    reshape_fraction: float = arg("fraction of characters given random part proportions (big heads, long "
                                  "arms, thick limbs) beyond MakeHuman's human range", default=0.0)
    root: Literal["estimated", "learned", "true"] = arg(
        "the canonical frame's g and h: from the mask's lowest pixels (estimated), that estimate corrected by "
        "the root net (learned), or the subject's true ones (the paper's protocol)",
                                             default="estimated")
    workers: int = arg("parallel worker processes", default=1)
    force: bool = arg("regenerate shards that already exist", default=False)


def run(cfg: SynthDatasetConfig) -> dict:
    from studio.synth.dataset import run_synth_dataset

    return run_synth_dataset(cfg)


COMMANDS = [Command(("synth", "dataset"), SynthDatasetConfig, run,
                    help="generate canonical-CNN training data (canonical masks, light channels, true shadows)")]
