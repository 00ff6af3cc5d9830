"""How sure the CNN is about the limbs (docs/cnn/README.md, "Why the blobs"): the thin-part IoU at several
thresholds, and the mean predicted occupancy on the truth's thin texels, on every 4th test entry.

    .venv/bin/python scripts/thin_thresholds.py CHECKPOINT DATASET
"""

from __future__ import annotations

import sys

import numpy as np


def main():
    import torch

    from reports.metrics import iou, thin_iou, thin_region
    from studio.bench.eval_split import predict_split
    from studio.canonical.checkpoint import load_model
    from studio.canonical.data import load_split

    torch.set_num_threads(1)
    ckpt, data = sys.argv[1], sys.argv[2]
    split = load_split(data, "test")
    idx = np.arange(0, len(split), 4)
    model, cfg, _ = load_model(ckpt)
    pred = predict_split(model, split, idx, cfg.illumination)
    ref = split.masks("shadow", idx)
    for t in (0.2, 0.3, 0.4, 0.5):
        print(f"threshold {t}: IoU {np.nanmean(iou(pred, ref, t)):.3f}, thin-part IoU {np.nanmean(thin_iou(pred, ref, t)):.3f}")
    region = thin_region(ref)
    print(f"{len(idx)} entries; mean occupancy on the truth's thin texels {pred[region & ref].mean():.3f}, "
          f"on the thin region's background {pred[region & ~ref].mean():.3f}")


if __name__ == "__main__":
    main()
