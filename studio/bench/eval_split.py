"""``studio eval``: the Table 3 analog and the Fig. 6 theta chart on a dataset split (and the limb score's).

For every entry: the CNN's canonical shadow, baseline (a)'s (planar homography) and
baseline (b)'s (inflated silhouette), all scored against the true mesh's canonical shadow
on the same canonical frame (RMSE, IoU and Dice at 0.5 / 0.95 / 0.99, and the IoU on the truth's
thin parts, ``iou_thin@0.5``: :func:`reports.metrics.thin_iou`), and Dice and the thin-part IoU in 18
theta bins of 10 degrees. ``cnn_fallback`` is the CNN with baseline (b)'s shadow on the entries whose mask
shape is unusual, as ``studio process`` renders by default (:mod:`studio.canonical.predict`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from calib.errors import InputError
from calib.fileio import check_writable, write_image_atomic, write_json_atomic, write_text_atomic
from reports.charts import theta_chart as chart
from reports.metrics import PAPER_THRESHOLDS, binned_mean, mask_scores, root_errors, summarize
from studio.canonical.baseline_planar import planar_shadow
from studio.canonical.checkpoint import load_model
from studio.canonical.data import dataset_config, entry_camera, entry_frame, inflated_split, load_split, unpack_masks
from studio.canonical.inputs import batch_inputs, forward
from studio.canonical.prior import attach_priors
from studio.console import info, progress

THETA_EDGES = np.arange(0, 181, 10)
METHODS = ("cnn", "baseline_a", "baseline_b")


def predict_split(model, split, idx, variant: str, batch_size: int = 16, device: str = "cpu",
                  prior: bool = False, flip: bool = False) -> np.ndarray:
    """(K, N, N) float32 occupancy predicted by ``model`` for entries ``idx`` (``flip``: with
    horizontal-flip test-time averaging, :func:`studio.canonical.inputs.forward`)."""
    out = []
    model.eval()
    batches = [idx[s:s + batch_size] for s in range(0, len(idx), batch_size)]
    for b in progress(batches, total=len(batches), description="CNN"):
        x, _ = batch_inputs(split, b, variant, prior=prior)
        out.append(forward(model, x, device, flip))
    return np.concatenate(out)


def baseline_split(split, idx, pad: float) -> np.ndarray:
    """(K, N, N) float32 baseline (a) shadows for entries ``idx``."""
    w = int(split.arrays["image_width"])
    out = []
    for i in progress(idx, total=len(idx), description="baseline (a)"):
        mask = unpack_masks(split.arrays["image"][i], w)
        out.append(planar_shadow(mask, entry_camera(split, i), entry_frame(split, i, pad),
                                 split.arrays["light"][i]))
    return np.stack(out)


def unusual_entries(split, idx, checkpoint) -> np.ndarray:
    """(K,) bool: the entries ``idx`` whose canonical mask's shape is unusual by the statistics shipped beside
    ``checkpoint`` (all False where there are none)."""
    from studio.canonical.ood import MaskShapeModel

    shape = MaskShapeModel.beside(checkpoint)
    if shape is None:
        return np.zeros(len(idx), bool)
    return np.array([shape.unusual(c) is not None for c in split.masks("canon", idx)], bool)


def score(preds: dict[str, np.ndarray], ref, theta) -> dict:
    """Per-method summaries (mean/std of every score) and Dice@0.5 per theta bin.

    ``preds``: method -> (K, N, N) occupancy; ``ref``: (K, N, N) bool; ``theta``: (K,) degrees.
    """
    result = {"n": int(len(ref)), "thresholds": list(PAPER_THRESHOLDS), "methods": {}}
    for name, p in preds.items():
        s = mask_scores(p, ref)
        bins = binned_mean(s["dice@0.5"], theta, THETA_EDGES)
        thin = binned_mean(s["iou_thin@0.5"], theta, THETA_EDGES)
        result["methods"][name] = {
            "summary": {k: summarize(v) for k, v in s.items()},
            "theta_bins": {"edges": THETA_EDGES.tolist(), "dice_mean": bins["mean"].tolist(),
                           "dice_std": bins["std"].tolist(), "count": bins["count"].tolist(),
                           "thin_iou_mean": thin["mean"].tolist(), "thin_iou_std": thin["std"].tolist()},
            "per_entry": {k: np.round(np.asarray(v, float), 4).tolist() for k, v in s.items()},
        }
    return result


def markdown_table(result: dict) -> str:
    """The Table 3 analog as Markdown (mean ± std)."""
    keys = ["rmse"] + [f"{m}@{t:g}" for t in result["thresholds"] for m in ("iou", "dice")]
    keys += [k for k in ("iou_thin@0.5",) if all(k in r["summary"] for r in result["methods"].values())]
    lines = ["| method | " + " | ".join(keys) + " |", "|---" * (len(keys) + 1) + "|"]
    for name, r in result["methods"].items():
        cells = [f"{r['summary'][k]['mean']:.3f} ± {r['summary'][k]['std']:.3f}" for k in keys]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + f"\n\n{result['n']} entries.\n"


def theta_chart(result: dict, path, score: str = "dice") -> Path:
    """Dice@0.5 (the paper's Fig. 6) or, with ``score="thin_iou"``, the IoU on the truth's thin parts, per
    10-degree theta bin, one line per method."""
    series = {name: (r["theta_bins"][f"{score}_mean"], r["theta_bins"][f"{score}_std"])
              for name, r in result["methods"].items()}
    return chart(THETA_EDGES[:-1] + 5, series, path, {"dice": "Dice @ 0.5", "thin_iou": "IoU on thin parts @ 0.5"}[score])


def example_grid(split, idx, preds: dict[str, np.ndarray], path, count: int = 8) -> Path:
    """A PNG of ``count`` entries: canonical mask | truth | each method (255 = occupied)."""
    pick = np.linspace(0, len(idx) - 1, min(count, len(idx))).astype(int)
    rows = []
    for j in pick:
        i = idx[j]
        tiles = [split.masks("canon", [i])[0], split.masks("shadow", [i])[0]]
        tiles += [p[j] for p in preds.values()]
        row = np.concatenate([np.pad(np.asarray(t, np.float32), 1, constant_values=0.5) for t in tiles], 1)
        rows.append(row)
    img = (np.concatenate(rows, 0) * 255).astype(np.uint8)
    return write_image_atomic(path, np.repeat(img[..., None], 3, axis=2))


def evaluate(checkpoint, data_root, split_name: str = "test", limit: int = 0, batch_size: int = 16,
             device: str = "cpu", flip: bool = False) -> tuple[dict, dict[str, np.ndarray], np.ndarray, object]:
    """Score the CNN in ``checkpoint`` and baselines (a) and (b) on a split; returns (result, preds, idx, split)."""
    split = load_split(data_root, split_name)
    pad = float(dataset_config(data_root)["pad"])
    model, cfg, _ = load_model(checkpoint, device=device)
    if cfg.n != split.n:
        raise InputError(f"{checkpoint}: model is N = {cfg.n} but {data_root} is N = {split.n}")
    idx = np.arange(len(split)) if not limit else np.arange(min(limit, len(split)))
    if cfg.prior:
        attach_priors(split, pad)
    preds = {"cnn": predict_split(model, split, idx, cfg.illumination, batch_size, device, cfg.prior, flip),
             "baseline_a": baseline_split(split, idx, pad),
             "baseline_b": inflated_split(split, idx, pad)}
    unusual = unusual_entries(split, idx, checkpoint)
    preds["cnn_fallback"] = np.where(unusual[:, None, None], preds["baseline_b"], preds["cnn"])
    ref = split.masks("shadow", idx)
    result = score(preds, ref, split.arrays["theta"][idx])
    a = split.arrays
    err = root_errors(a["g"][idx], a["h"][idx], a["g_true"][idx], a["h_true"][idx])  # the dataset's floor: z = 0
    result["subject"] = {k: summarize(v) for k, v in err.items()}
    result["unusual_entries"] = int(unusual.sum())
    result.update({"checkpoint": str(checkpoint), "data": str(data_root), "split": split_name,
                   "model": cfg.to_dict(), "flip_average": flip})
    return result, preds, idx, split


def set_torch_threads(threads: int) -> None:
    """Let torch use ``threads`` CPU threads (at least 1)."""
    import torch

    torch.set_num_threads(max(1, threads))


def dataset_root(data, wanted: str | None = None) -> str:
    """The protocol of dataset ``data``: "estimated" or "true" g and h (its config's ``root``; older
    datasets are "estimated"); one-line InputError if ``wanted`` is another."""
    root = dataset_config(data).get("root", "estimated")
    if wanted is not None and wanted != root:
        raise InputError(f"{data}: was made with the {root} root, not the {wanted} one; make a dataset for "
                         f"it with `studio synth dataset OUT --root {wanted}`")
    return root


def run_eval_split(checkpoint, data, out, split: str = "test", limit: int = 0, batch_size: int = 16,
                   device: str = "cpu", threads: int = 2, force: bool = False, flip: bool = False,
                   root: str | None = None) -> dict:
    """``studio eval`` on a dataset split: eval.json, eval.md, theta_dice.png and examples.png in ``out``.
    ``root``: the protocol the dataset must have (None: whichever it has; it is reported)."""
    root = dataset_root(data, root)
    set_torch_threads(threads)
    out = Path(out)
    paths = {k: out / f for k, f in [("json", "eval.json"), ("md", "eval.md"), ("chart", "theta_dice.png"),
                                      ("thin_chart", "theta_thin.png"), ("grid", "examples.png")]}
    for p in paths.values():
        check_writable(p, force)
    result, preds, idx, split_data = evaluate(checkpoint, data, split, limit, batch_size, device, flip)
    result["root"] = root
    table = markdown_table(result)
    subj = result["subject"]
    table += (f"\nSubject from one camera: g error {subj['g_err_cm']['mean']:.1f} ± "
              f"{subj['g_err_cm']['std']:.1f} cm, |h error| {subj['h_err_pct']['mean']:.1f} ± "
              f"{subj['h_err_pct']['std']:.1f} %.\n"
              f"\ncnn_fallback: the CNN, with baseline (b) on the {result['unusual_entries']} entries whose mask "
              "shape is unusual (what studio process renders by default).\n")
    write_json_atomic(paths["json"], result)
    write_text_atomic(paths["md"], f"# Canonical shadows, split {split!r} of {data} ({root} root)\n\n{table}")
    theta_chart(result, paths["chart"])
    theta_chart(result, paths["thin_chart"], "thin_iou")
    example_grid(split_data, idx, {m: preds[m] for m in METHODS}, paths["grid"])
    info(table)
    info(f"wrote {', '.join(str(p) for p in paths.values())}")
    return result
