"""``studio train DATA --out CKPT``: train the canonical shadow CNN on a ``studio synth dataset`` folder;
an adapter over :mod:`studio.canonical.train`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from studio.cliargs import Command, arg


@dataclass
class TrainConfig:
    data: list[Path] = arg("dataset folder(s) from `studio synth dataset` (several train together, "
                           "e.g. natural and reshaped bodies)", positional=True)
    out: Path = arg("checkpoint to write (best weights; <stem>.last.pt holds the resumable state)",
                    default=Path("shadow_cnn.pt"))
    n_down: int = arg("encoder downsampling blocks (latent side = N / 2^n_down)", default=3)
    latent_kernel: int = arg("kernel size of the shadow transformation blocks", default=7)
    latent_channels: int = arg("channels of the shadow transformation blocks", default=64)
    base_channels: int = arg("channels of the first encoder block", default=16)
    separable: bool = arg("depthwise-separable large kernels (the efficient variant)", default=False)
    skips: bool = arg("U-Net skip connections between encoder and decoder", default=False)
    illumination: Literal["light", "light+camera"] = arg("illumination channel variant", default="light")
    prior: bool = arg("add baseline (b)'s shadow (inflated silhouette) as an input channel", default=False)
    epochs: int = arg("maximum epochs (early stopping usually ends sooner)", default=60)
    batch_size: int = arg("batch size", default=16)
    lr: float = arg("Adam learning rate", default=1e-4)
    patience: int = arg("early stopping: epochs without a 1%% relative improvement", default=5)
    max_train: int = arg("use at most this many training entries (0 = all)", default=0)
    max_steps: int = arg("stop after this many optimiser steps (0 = no limit)", default=0)
    max_minutes: float = arg("stop after the epoch that ends past this many minutes (0 = no limit)", default=0.0)
    epoch_size: int = arg("entries per epoch, a fresh random subset each (0 = a full pass)", default=0)
    loss: Literal["l1", "l1+dice"] = arg("training loss: L1, or L1 plus --dice-weight x soft Dice (IoU-aware)",
                                         default="l1")
    dice_weight: float = arg("the soft Dice term's weight beside L1 (with --loss l1+dice)", default=0.5)
    schedule: Literal["constant", "cosine"] = arg("learning rate: constant, or a cosine from --lr to 0 over "
                                                  "--max-steps", default="constant")
    device: str = arg("torch device: cpu, cuda, cuda:1", default="cpu")
    threads: int = arg("CPU threads for torch", default=2)
    seed: int = arg("random seed (validation split, order, init)", default=0)
    resume: bool = arg("continue from <stem>.last.pt if it exists", default=False)
    init: Path | None = arg("start from this checkpoint's weights (same architecture; new optimiser)",
                            default=None)
    force: bool = arg("start over even if the checkpoint exists", default=False)


def run(cfg: TrainConfig):
    from studio.canonical.train import run_train

    return run_train(cfg)


COMMANDS = [Command(("train",), TrainConfig, run, help="train the canonical shadow CNN (L1 or L1 + Dice, Adam, early stopping)")]
