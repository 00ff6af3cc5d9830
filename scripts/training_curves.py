"""Validation L1 against optimiser steps, for several ``studio train`` runs (a PNG and JSON).

    python scripts/training_curves.py OUT.png LABEL=RUN.last.pt [LABEL=RUN.last.pt ...] [--offset LABEL=K] [--since K]

Each run's history comes from its resumable checkpoint. ``--offset LABEL=K`` shifts a run
that started (``--init``) from another run's weights by the K steps that run had taken,
so runs that share a start line up.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def history(path) -> list[dict]:
    from studio.canonical.checkpoint import read_checkpoint

    blob = read_checkpoint(path)
    return blob.get("train", {}).get("state", {}).get("history") or blob.get("meta", {}).get("history", [])


def main(argv=None) -> int:
    from calib.fileio import write_json_atomic
    from reports.charts import pyplot, save_figure

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("runs", nargs="+", help="LABEL=checkpoint")
    ap.add_argument("--offset", action="append", default=[], help="LABEL=steps taken before the run")
    ap.add_argument("--since", type=int, default=0, help="plot only epochs that end after this step")
    a = ap.parse_args(argv)
    offsets = {k: int(v) for k, v in (o.split("=", 1) for o in a.offset)}
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.5))
    curves = {}
    for spec in a.runs:
        label, path = spec.split("=", 1)
        hist = [h for h in history(path) if offsets.get(label, 0) + h["step"] > a.since]
        x = [offsets.get(label, 0) + h["step"] for h in hist]  # steps at the end of each epoch
        y = [h["val_l1"] for h in hist]
        curves[label] = {"checkpoint": path, "steps": x, "val_l1": y}
        ax.plot(x, y, marker="o", ms=3, label=label)
    ax.set_xlabel("optimiser steps")
    ax.set_ylabel("validation L1")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    save_figure(fig, a.out, dpi=120)
    write_json_atomic(a.out.with_suffix(".json"), curves)
    print(f"wrote {a.out} and {a.out.with_suffix('.json')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
