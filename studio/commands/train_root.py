"""``studio train-root DATA... --out root_net.pt``: fit the learned root (:mod:`studio.canonical.root_net`);
an adapter over :mod:`studio.canonical.root_train`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from calib.errors import InputError
from studio.cliargs import Command, arg


@dataclass
class TrainRootConfig:
    data: list[Path] = arg("dataset folder(s) from `studio synth dataset` (estimated root, N 128, pad 1.3)",
                           positional=True)
    out: Path = arg("weights to write (the best epoch by the validation g error)")
    epochs: int = arg("epochs", default=20)
    batch_size: int = arg("batch size", default=64)
    lr: float = arg("Adam learning rate (cosine to 0 over the run)", default=1e-3)
    threads: int = arg("CPU threads for torch", default=1)
    seed: int = arg("random seed", default=0)
    pool: int = arg("average the canonical mask over pool x pool texels: 1, 2 or 4", default=2)
    channels: int = arg("channels of the first convolution stage", default=16)
    force: bool = arg("overwrite --out", default=False)


def run(cfg: TrainRootConfig):
    from studio.canonical.root_net import RootNetConfig
    from studio.canonical.root_train import RootTrainSettings, fit_root_net

    settings = RootTrainSettings(epochs=cfg.epochs, batch_size=cfg.batch_size, lr=cfg.lr, seed=cfg.seed,
                                 threads=cfg.threads)
    try:
        net = RootNetConfig(channels=cfg.channels, pool=cfg.pool)
    except ValueError as e:
        raise InputError(f"studio train-root: {e}") from None
    return fit_root_net(cfg.data, cfg.out, settings, net, force=cfg.force)


COMMANDS = [Command(("train-root",), TrainRootConfig, run,
                    help="train the learned root: one view's floor contact point g from its canonical mask")]
