"""Fit the canonical-mask shape statistics of studio.canonical.ood and write them next to the weights.

    python scripts/fit_mask_shape.py DATASET [DATASET ...] --out studio/weights/shadow_cnn_128.ood.json \
        [--sequence SEQ_DIR ...]

Fits :class:`studio.canonical.ood.MaskShapeModel` (mean, Ledoit-Wolf covariance, threshold =
99th percentile of the training distances) on the canonical masks of every DATASET's train
split (the datasets the weights were trained on, or fresh ones made with the same settings;
``studio synth dataset --help``), then reports the distances on each dataset's test split
(unseen bodies and motions) and, for every ``--sequence`` (a synthetic or real sequence
folder), on the canonical masks of each camera's frames (g and h from the mask, as
``studio process`` does). The measurements are stored in the JSON's ``source``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from calib.errors import InputError  # noqa: E402
from calib.virtual import CanonicalFrame  # noqa: E402
from studio.canonical.canonicalize import canonical_mask, estimate_subject  # noqa: E402
from studio.canonical.data import dataset_config, load_split  # noqa: E402
from studio.canonical.ood import MaskShapeModel, mask_descriptor  # noqa: E402


def split_descriptors(root, split: str) -> np.ndarray:
    s = load_split(root, split, keys=("canon",))
    return np.stack([mask_descriptor(c) for c in s.masks("canon", np.arange(len(s)))])


def sequence_descriptors(seq_dir, n: int, pad: float) -> np.ndarray:
    from studio.sequence import open_sequence

    seq = open_sequence(seq_dir)
    floor = seq.rig.floor_or_default()
    out = []
    for f in seq.frames:
        for name in seq.names:
            cam, mask = seq.camera(name), seq.mask(name, f)
            if not mask.any():
                continue
            est = estimate_subject(mask, cam, floor)
            frame = CanonicalFrame(est.g, est.h, n=n, pad=pad, up=floor.normal)
            out.append(mask_descriptor(canonical_mask(mask, cam, frame)))
    return np.stack(out)


def summary(model: MaskShapeModel, desc: np.ndarray) -> dict:
    d = model.distances(desc)
    p = np.percentile(d, [50, 90, 99])
    return {"entries": len(d), "median": round(float(p[0]), 3), "p90": round(float(p[1]), 3),
            "p99": round(float(p[2]), 3), "max": round(float(d.max()), 3),
            "fraction_over": round(float(np.mean(d > model.threshold)), 4)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("datasets", nargs="+", type=Path, help="dataset folders (studio synth dataset) with a train split")
    ap.add_argument("--out", type=Path, required=True, help="the statistics JSON to write")
    ap.add_argument("--sequence", type=Path, action="append", default=[],
                    help="a sequence folder whose canonical masks are scored too (repeatable)")
    args = ap.parse_args(argv)
    configs = [dataset_config(d) for d in args.datasets]
    ns = {(c["n"], c["pad"]) for c in configs}
    if len(ns) != 1:
        raise InputError(f"datasets differ in N or pad: {sorted(ns)}")
    n, pad = ns.pop()
    train = [split_descriptors(d, "train") for d in args.datasets]
    source = {"datasets": [{"path": str(d), "config": c, "train_entries": len(x)}
                           for d, c, x in zip(args.datasets, configs, train)],
              "n": n, "pad": pad, "command": "python scripts/fit_mask_shape.py " + " ".join(argv or sys.argv[1:])}
    model = MaskShapeModel.fit(np.concatenate(train), source)
    measured = {"train": summary(model, np.concatenate(train))}
    for d, x in zip(args.datasets, train):
        measured[f"train {d}"] = summary(model, x)
        try:
            measured[f"test {d}"] = summary(model, split_descriptors(d, "test"))
        except InputError as e:
            print(f"no test split: {e}")
    for s in args.sequence:
        measured[f"sequence {s}"] = summary(model, sequence_descriptors(s, n, pad))
    model = MaskShapeModel(model.mean, model.scale, model.precision, model.threshold,
                           {**model.source, "measured": measured})
    model.save(args.out)
    print(f"threshold {model.threshold:.3f} (99th percentile of {model.source['entries']} train distances), "
          f"shrinkage {model.source['shrinkage']:.4f}; wrote {args.out}")
    for k, v in measured.items():
        print(f"  {k}: {v}")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except InputError as e:
        sys.exit(f"error: {e}")
