"""``studio bench flags``: how well the failure flags of ``studio process`` catch the frames where a
method's IoU against the truth falls below 0.5, on synthetic sequences (:mod:`studio.pipeline.flags`).

Each sequence is processed (no renders; a median smoother, so that ``cnn_median_window5`` is scored
too) into ``WORK/<name>`` (a rerun continues those runs), and the per-sequence precision and recall
are pooled: precision = flagged and bad / flagged, recall = flagged and bad / bad, summed over the
sequences.
"""

from __future__ import annotations

import time
from pathlib import Path

from reports.charts import precision_recall_chart
from studio.bench.publish import machine_info, publish
from studio.console import get_console, info, table

TEMPORAL = "median:window=5"


def process_sequence(seq: Path, out: Path, resolution: int) -> dict:
    """``studio process SEQ --no-render --temporal median:window=5`` into ``out`` (continuing an earlier
    run there: only what changed is redone); the summary."""
    from studio.pipeline.hull_stage import HullConfig
    from studio.pipeline.process import ProcessOptions, run_process
    from studio.pipeline.scene import SceneRequest

    return run_process(ProcessOptions(scene=SceneRequest(seq_dir=Path(seq)), out=Path(out), render=False,
                                      temporal=[TEMPORAL], hull=HullConfig(resolution=resolution)))


def pooled(per_sequence: dict[str, dict]) -> dict:
    """method -> flag -> {precision, recall, hits, flagged, bad, frames} summed over the sequences."""
    out: dict = {}
    for pr in per_sequence.values():
        for m, per in pr.items():
            for flag, v in per.items():
                acc = out.setdefault(m, {}).setdefault(flag, {"hits": 0, "flagged": 0, "bad": 0, "frames": 0})
                for k in acc:
                    acc[k] += v[k]
    for per in out.values():
        for v in per.values():
            v["precision"] = v["hits"] / v["flagged"] if v["flagged"] else None
            v["recall"] = v["hits"] / v["bad"] if v["bad"] else None
    return out


def chart(results: dict, path: Path) -> Path:
    rows = [{"label": f"{m}: {flag}", **v} for m, per in results["pooled"].items() for flag, v in per.items()
            if v["flagged"] or v["bad"]]
    return precision_recall_chart(rows, path, "failure flags: catching IoU < 0.5 against the truth (pooled)")


def run_bench_flags(sequences: list[Path], out: Path, work: Path, resolution: int = 128, force: bool = False) -> dict:
    """Process every sequence, pool the flags' precision and recall, write ``out`` (JSON) and its chart
    (``force``: overwrite them)."""
    from calib.fileio import check_writable

    check_writable(out, force)
    t0 = time.perf_counter()
    per_sequence, seconds = {}, {}
    for seq in sequences:
        t = time.perf_counter()
        summary = process_sequence(seq, Path(work) / Path(seq).name, resolution)
        per_sequence[str(seq)] = summary["failure_flags"]["precision_recall"]
        seconds[str(seq)] = round(time.perf_counter() - t, 1)
    results = {"per_sequence": per_sequence, "pooled": pooled(per_sequence)}
    rows = [(m, flag, f"{v['precision']:.2f}" if v["precision"] is not None else "-",
             f"{v['recall']:.2f}" if v["recall"] is not None else "-", str(v["flagged"]), str(v["bad"]))
            for m, per in results["pooled"].items() for flag, v in per.items()]
    get_console().print(table("failure flags, pooled", ["method", "flag", "precision", "recall", "flagged", "bad"], rows))
    doc = {"bench": "flags", "sequences": [str(s) for s in sequences], "resolution": resolution,
           "limit": 0.5, "seconds": seconds, "total_s": round(time.perf_counter() - t0, 1),
           "machine": machine_info("numpy", "torch"), "results": results}
    info(f"flags: {len(sequences)} sequences in {doc['total_s']:.0f} s")
    return publish(out, doc, chart)
