"""``studio eval CKPT DATA``: the Table 3 analog and the Fig. 6 theta chart for the CNN and baselines (a) and (b)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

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
    force: bool = arg("overwrite existing outputs", default=False)


def run(cfg: EvalConfig) -> None:
    import torch

    from calib.fileio import check_writable, write_json_atomic, write_text_atomic
    from studio.bench.eval_split import evaluate, example_grid, markdown_table, theta_chart
    from studio.console import info

    torch.set_num_threads(max(1, cfg.threads))
    if not (cfg.data / "dataset.json").exists() and (cfg.data / "calib.json").exists():
        return run_sequence(cfg)
    paths = {k: cfg.out / f for k, f in [("json", "eval.json"), ("md", "eval.md"),
                                          ("chart", "theta_dice.png"), ("grid", "examples.png")]}
    for p in paths.values():
        check_writable(p, cfg.force)
    result, preds, idx, split = evaluate(cfg.checkpoint, cfg.data, cfg.split, cfg.limit, cfg.batch_size,
                                         cfg.device)
    table = markdown_table(result)
    subj = result["subject"]
    table += (f"\nSubject from one camera: g error {subj['g_err_cm']['mean']:.1f} ± "
              f"{subj['g_err_cm']['std']:.1f} cm, |h error| {subj['h_err_pct']['mean']:.1f} ± "
              f"{subj['h_err_pct']['std']:.1f} %.\n")
    write_json_atomic(paths["json"], result)
    write_text_atomic(paths["md"], f"# Canonical shadows, split {cfg.split!r} of {cfg.data}\n\n{table}")
    theta_chart(result, paths["chart"])
    example_grid(split, idx, preds, paths["grid"])
    info(table)
    info(f"wrote {', '.join(str(p) for p in paths.values())}")


def run_sequence(cfg: EvalConfig) -> None:
    from calib.fileio import check_writable, write_json_atomic, write_text_atomic
    from studio.bench.eval_sequence import METHODS, evaluate_sequence, example_grid, theta_chart
    from studio.console import info

    js, md = cfg.out / "eval_sequence.json", cfg.out / "eval_sequence.md"
    chart, grid = cfg.out / "theta_iou.png", cfg.out / "examples.png"
    for p in (js, md, chart, grid):
        check_writable(p, cfg.force)
    r, examples = evaluate_sequence(cfg.checkpoint, cfg.data, cfg.cameras or None, cfg.lights,
                                    limit=cfg.limit, device=cfg.device)
    s = r["summary_over_frames"]
    lines = [f"# Canonical shadows on {r['character']} ({r['motion']}), {r['n_frames']} frames, "
             f"cameras {', '.join(r['cameras'])}, {cfg.lights} lights per frame", "",
             "| method | IoU@0.5 (mean ± std over frames) | Dice@0.5 |", "|---|---|---|"]
    for m in METHODS:
        lines.append(f"| {m} | {s[m + '_iou']['mean']:.3f} ± {s[m + '_iou']['std']:.3f} | "
                     f"{s[m + '_dice']['mean']:.3f} ± {s[m + '_dice']['std']:.3f} |")
    g, h = r["subject"]["g_err_cm"], r["subject"]["h_err_pct"]
    by_cam = ", ".join(f"{c} {v['mean']:.1f}" for c, v in r["subject"]["g_err_cm_by_camera"].items())
    lines += ["", f"Subject from one camera: g error {g['mean']:.1f} ± {g['std']:.1f} cm (by camera: {by_cam}), "
              f"|h error| {h['mean']:.1f} ± {h['std']:.1f} %."]
    lines += ["", "`theta_iou.png`: IoU against the camera-light angle. `examples.png`: the middle frame, one row "
              "per camera and light: the canonical mask, then cnn, baseline_a and baseline_b over the truth "
              "(white both, red missed, cyan spurious)."]
    write_json_atomic(js, r)
    write_text_atomic(md, "\n".join(lines) + "\n")
    theta_chart(r, chart, cfg.lights)
    example_grid(examples, grid)
    info("\n".join(lines))
    info(f"wrote {js}, {md}, {chart}, {grid}")


COMMANDS = [Command(("eval",), EvalConfig, run, help="score the CNN and baselines (a) and (b) on a dataset split or sequence")]
