"""``studio eval CKPT DATA``: the Table 3 analog and the Fig. 6 theta chart for the CNN and baseline (a)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from studio.cliargs import Command, arg


@dataclass
class EvalConfig:
    checkpoint: Path = arg("CNN checkpoint (.pt)", positional=True)
    data: Path = arg("dataset folder (from `studio synth dataset`)", positional=True)
    out: Path = arg("output folder for eval.json, eval.md, theta_dice.png, examples.png",
                    default=Path("eval_out"))
    split: str = arg("dataset split to score", default="test")
    limit: int = arg("score only the first K entries (0 = all)", default=0)
    batch_size: int = arg("inference batch size", default=16)
    device: str = arg("torch device", default="cpu")
    threads: int = arg("CPU threads for torch", default=2)
    force: bool = arg("overwrite existing outputs", default=False)


def run(cfg: EvalConfig) -> None:
    import torch

    from calib.fileio import check_writable, write_json_atomic, write_text_atomic
    from studio.canonical.evaluate import evaluate, example_grid, markdown_table, theta_chart
    from studio.console import info

    torch.set_num_threads(max(1, cfg.threads))
    paths = {k: cfg.out / f for k, f in [("json", "eval.json"), ("md", "eval.md"),
                                          ("chart", "theta_dice.png"), ("grid", "examples.png")]}
    for p in paths.values():
        check_writable(p, cfg.force)
    result, preds, idx, split = evaluate(cfg.checkpoint, cfg.data, cfg.split, cfg.limit, cfg.batch_size,
                                         cfg.device)
    table = markdown_table(result)
    subj = result["subject"]
    table += (f"\nSubject from one camera: g error {subj['g_error_cm']['mean']:.1f} ± "
              f"{subj['g_error_cm']['std']:.1f} cm, |h error| {subj['h_abs_error_percent']['mean']:.1f} ± "
              f"{subj['h_abs_error_percent']['std']:.1f} %.\n")
    write_json_atomic(paths["json"], result)
    write_text_atomic(paths["md"], f"# Canonical shadows, split {cfg.split!r} of {cfg.data}\n\n{table}")
    theta_chart(result, paths["chart"])
    example_grid(split, idx, preds, paths["grid"])
    info(table)
    info(f"wrote {', '.join(str(p) for p in paths.values())}")


COMMANDS = [Command(("eval",), EvalConfig, run, help="score the CNN and baseline (a) on a dataset split")]
