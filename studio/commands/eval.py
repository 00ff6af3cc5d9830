"""``studio eval CKPT DATA``: the Table 3 analog and the Fig. 6 theta chart for the CNN and baselines (a) and (b);
an adapter over :mod:`studio.bench.eval_split` and :mod:`studio.bench.eval_sequence`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from studio.cliargs import Command, arg


@dataclass
class EvalConfig:
    checkpoint: Path = arg("CNN checkpoint (.pt)", positional=True)
    data: Path = arg("dataset folder (from `studio synth dataset`), or a synthetic sequence folder "
                     "with truth/ (scores characters never trained on)", positional=True)
    out: Path = arg("output folder for eval.json, eval.md, theta_dice.png, examples.png (a sequence: "
                    "eval_sequence.json, eval_sequence.md, theta_iou.png, examples.png)",
                    default=Path("eval_out"))
    split: str = arg("dataset split to score", default="test")
    cameras: list[str] = arg("sequence cameras to predict from (default: all)", default_factory=list)
    lights: int = arg("sequence: lights per frame, spread over theta 0-180", default=6)
    limit: int = arg("score only the first K entries / sequence frames (0 = all)", default=0)
    batch_size: int = arg("inference batch size", default=16)
    device: str = arg("torch device", default="cpu")
    threads: int = arg("CPU threads for torch", default=2)
    root: Literal["estimated", "learned", "true"] | None = arg(
        "dataset split: the protocol, g and h from the mask (estimated, or learned: corrected by the root net) "
        "or the subject's true ones (the paper's); the dataset must have been made so (studio synth dataset --root). "
        "Sequence: the root the CNN's input is canonicalised on (default: the checkpoint's)",
        default=None)
    flip_average: bool = arg("dataset split: horizontal-flip test-time averaging for the CNN (twice the cost)",
                             default=False)
    force: bool = arg("overwrite existing outputs", default=False)


def run(cfg: EvalConfig) -> dict:
    from studio.bench.eval_sequence import run_eval_sequence
    from studio.bench.eval_split import run_eval_split

    if not (cfg.data / "dataset.json").exists() and (cfg.data / "calib.json").exists():
        return run_eval_sequence(cfg.checkpoint, cfg.data, cfg.out, cfg.cameras or None, cfg.lights,
                                 limit=cfg.limit, device=cfg.device, threads=cfg.threads, force=cfg.force,
                                 root=cfg.root)
    return run_eval_split(cfg.checkpoint, cfg.data, cfg.out, cfg.split, cfg.limit, cfg.batch_size, cfg.device,
                          threads=cfg.threads, force=cfg.force, flip=cfg.flip_average, root=cfg.root)


COMMANDS = [Command(("eval",), EvalConfig, run, help="score the CNN and baselines (a) and (b) on a dataset split or sequence")]
