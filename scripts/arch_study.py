"""Summarise the architecture study of docs/cnn/README.md ("Why the blobs"): each variant's test-split
scores (from its ``studio eval`` folder), its parameters, FLOPs and CPU time per frame in batches of 8
(timed here, one after the other in one run, so their ratios compare), as JSON and a speed-accuracy chart.

    .venv/bin/python scripts/arch_study.py OUT NAME=CKPT:EVAL_DIR ... [--threads 2] [--repeats 10]
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("variants", nargs="+", help="NAME=CHECKPOINT:EVAL_DIR")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=10)
    a = ap.parse_args()

    import torch

    from calib.fileio import write_json_atomic
    from reports.charts import pareto_chart
    from studio.bench.cnn import time_model
    from studio.canonical.checkpoint import read_checkpoint
    from studio.canonical.model import build_model, count_parameters

    torch.set_num_threads(a.threads)
    rows = []
    for spec in a.variants:
        name, rest = spec.split("=", 1)
        ckpt, ev = rest.split(":", 1)
        blob = read_checkpoint(ckpt)
        cfg = blob["config"]
        s = json.loads((Path(ev) / "eval.json").read_text())["methods"]["cnn"]["summary"]
        t = time_model(cfg, 8, repeats=a.repeats)
        settings = blob["meta"].get("settings", {})
        rows.append({"name": name, "checkpoint": ckpt, "model": cfg.to_dict(),
                     "parameters": count_parameters(build_model(cfg)), "gflops_per_frame": t["gflops_per_frame"],
                     "ms_per_frame_batch8": t["ms_per_frame"], "iou@0.5": s["iou@0.5"]["mean"],
                     "dice@0.5": s["dice@0.5"]["mean"], "iou_thin@0.5": s["iou_thin@0.5"]["mean"],
                     "steps": settings.get("max_steps"), "loss": settings.get("loss"), "schedule": settings.get("schedule")})
        print(f"{name}: IoU {rows[-1]['iou@0.5']:.3f}, thin {rows[-1]['iou_thin@0.5']:.3f}, "
              f"{rows[-1]['ms_per_frame_batch8']:.1f} ms/frame, {rows[-1]['parameters']:,} parameters")
    a.out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(a.out / "summary.json", {"threads": a.threads, "load_average": os.getloadavg(),
                                               "variants": rows}, force=True)
    points = [{"label": r["name"], "group": "cnn", "seconds_per_frame": r["ms_per_frame_batch8"] / 1000,
               "score": r[key], "score_name": label}
              for r in rows for key, label in (("iou@0.5", "IoU@0.5, test split"), ("iou_thin@0.5", "IoU on thin parts"))]
    pareto_chart(points, a.out / "speed_accuracy.png", title="Architectures at equal steps (CPU, batches of 8)")
    print(f"wrote {a.out / 'summary.json'} and {a.out / 'speed_accuracy.png'}")


if __name__ == "__main__":
    main()
