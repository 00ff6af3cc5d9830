"""Does a fixed blend of the CNN's occupancy with baseline (b)'s shadow bring the limbs back?

    .venv/bin/python scripts/blend_baseline.py CKPT DATASET [LIMIT]

Scores w * cnn + (1 - w) * baseline_b at 0.5 on the first LIMIT test entries (docs/cnn/README.md,
"Why the blobs"). An experiment script; studio does not use it.
"""
import sys, numpy as np, torch
torch.set_num_threads(1)
from studio.bench.eval_split import evaluate
from reports.metrics import mask_scores
limit = int(sys.argv[3]) if len(sys.argv) > 3 else 400
result, preds, idx, split = evaluate(sys.argv[1], sys.argv[2], limit=limit)
ref = split.masks("shadow", idx)
c, b = preds["cnn"], preds["baseline_b"]
def rep(name, p):
    s = mask_scores(p, ref)
    print(f"{name:28s} iou {np.nanmean(s['iou@0.5']):.4f} thin {np.nanmean(s['iou_thin@0.5']):.4f}")
rep("cnn", c); rep("b", b)
for w in (0.6, 0.7, 0.8, 0.9):
    rep(f"w={w}", w * c + (1 - w) * b)
