"""``studio bench temporal-limits``: how far temporal smoothing can cut the CNN's temporal error.

The temporal error of a prediction P against the hull R is the part of P's frame-to-frame change
that R's change does not explain (docs/design.md, metrics). Smoothing removes P's spurious
changes, but a smoother that does not know the body's true motion also removes P's real ones,
and then the error is R's own change. This bench puts the smoothers of ``--temporal`` beside
two bounds, all on the tracked CNN's canonical planes (:mod:`studio.pipeline.temporal_stage`),
scored with the pipeline's own :func:`studio.pipeline.scores.score_sequence`:

- ``cnn_static``: a median over the whole sequence, the extreme of smoothing (what any smoother
  tends to as its window grows);
- ``truth``: the true canonical shadow itself, a perfect predictor: no method can do better, and
  its error is what the hull's differences from the truth leave.

Per method: the mean canonical temporal error, its cut against the raw CNN, and the mean IoU
against the truth. It needs a synthetic sequence (with ``truth/``). Canonical only: the scene-space
error needs renders (``studio process --render-mode fast``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from calib.errors import InputError
from calib.fileio import check_writable
from reports.charts import pyplot, save_figure
from studio.bench.publish import machine_info, publish
from studio.console import get_console, info, table
from studio.pipeline.cnn_stage import Prediction, run_cnn_stage
from studio.pipeline.hull_stage import HullConfig, run_hull_stage
from studio.pipeline.scene import SceneRequest, build_scene
from studio.pipeline.scores import References, light_mean, score_sequence
from studio.pipeline.temporal_stage import method_name, run_temporal_stage



def truth_predictions(scene, hulls, preds, base: str = "cnn_track") -> None:
    """Add ``truth`` to every frame's predictions: the true shadow on ``base``'s canonical planes."""
    refs = References(scene, hulls)
    for f, p in preds.items():
        frame = p[base].canonical
        p["truth"] = Prediction(frame, refs.on("truth", f, frame).astype(np.float32), 0.0)


def method_rows(summary: dict) -> list[dict]:
    """Per method (light means): temporal error, its cut against the raw CNN, IoU against the truth."""
    base = light_mean(summary, "cnn", "temporal_err")
    rows = []
    for m in summary["methods"]:
        if m.startswith("baseline"):
            continue
        err = light_mean(summary, m, "temporal_err")
        rows.append({"method": m, "temporal_err": err, "cut_vs_cnn": 1 - err / base if base else None,
                     "vs_truth_iou": light_mean(summary, m, "vs_truth_iou"),
                     "flicker": light_mean(summary, m, "flicker")})
    return rows


def run_bench_temporal_limits(cfg) -> dict:
    """``cfg``: :class:`studio.commands.bench_temporal.BenchTemporalLimitsConfig` (any object with its fields)."""
    from studio.canonical.predict import ShadowPredictor

    out = check_writable(Path(cfg.out), cfg.force)
    scene = build_scene(SceneRequest(seq_dir=Path(cfg.seq_dir), frames=cfg.frames))
    if scene.seq.truth is None:
        raise InputError(f"{cfg.seq_dir}: temporal-limits needs a synthetic sequence with truth/ (studio synth sequence)")
    predictor = ShadowPredictor(cfg.checkpoint)
    hulls = run_hull_stage(scene, HullConfig(resolution=cfg.resolution, texture_size=predictor.n)).frames
    preds = run_cnn_stage(scene, predictor)
    window = len(preds) // 2 * 2 + 1  # odd, and the whole sequence
    whole = f"median:window={window}"
    given = [method_name(s) for s in cfg.temporal]
    run_temporal_stage(scene, predictor, preds, list(cfg.temporal) + ([] if method_name(whole) in given else [whole]))
    for p in preds.values():
        p["cnn_static"] = p[method_name(whole)] if method_name(whole) in given else p.pop(method_name(whole))
    truth_predictions(scene, hulls, preds)
    summary = score_sequence(scene, hulls, preds)
    rows = method_rows(summary)
    doc = {"command": f"studio bench temporal-limits {cfg.seq_dir} --temporal {' '.join(cfg.temporal)}",
           "sequence": str(cfg.seq_dir), "frames": len(preds), "camera": scene.mono, "static_window": window,
           "results": rows, **machine_info("numpy", "opencv-contrib-python-headless")}
    table_rows = [(r["method"], f"{r['temporal_err']:.3f}", f"{100 * r['cut_vs_cnn']:+.0f}%",
                   f"{r['vs_truth_iou']:.3f}") for r in rows]
    get_console().print(table(f"temporal error, {len(preds)} frames (canonical, against the hull)",
                              ["method", "temporal err", "cut vs cnn", "IoU vs truth"], table_rows))
    info("bounds: 'truth' is a perfect predictor; 'cnn_static' a median over the whole sequence")
    return publish(out, doc, limits_chart)


def limits_chart(rows, path) -> None:
    """Temporal error (bars) and IoU against the truth (dots) per method."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(max(6, 1.1 * len(rows)), 4))
    x = np.arange(len(rows))
    colours = ["0.3" if r["method"] == "cnn" else "seagreen" if r["method"] == "truth"
               else "0.7" if r["method"] == "cnn_static" else "steelblue" for r in rows]
    ax.bar(x, [r["temporal_err"] for r in rows], color=colours)
    ax.set_xticks(x, [r["method"].removeprefix("cnn_") for r in rows], rotation=30, ha="right", fontsize=8)
    ax.set_ylabel("canonical temporal error (bars)")
    twin = ax.twinx()
    twin.plot(x, [r["vs_truth_iou"] for r in rows], "o", color="darkorange")
    twin.set_ylabel("IoU against the truth (dots)")
    twin.set_ylim(0, 1.05)
    cnn = next((r["temporal_err"] for r in rows if r["method"] == "cnn"), None)
    if cnn is not None:
        ax.axhline(0.5 * cnn, color="crimson", ls="--", lw=1, label="half the CNN's error")
        ax.legend(fontsize=8, loc="upper center")
    ax.set_title("temporal smoothing against its bounds (truth: a perfect predictor)")
    fig.subplots_adjust(bottom=0.32)
    save_figure(fig, path)
