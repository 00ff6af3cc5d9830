"""Per-frame scores of ``studio process`` (DESIGN.md, Metrics).

Every shadow is compared on the CNN's own canonical plane (its g and h from one camera):
the reference mesh (the hull, and the true mesh when the sequence has one) is rasterised
on that plane, so that errors in g and h count once and are not hidden.
"""

from __future__ import annotations

import numpy as np

from recon.shadow import canonical_shadow
from reports.metrics import dice, iou


def score_frame(cnn, hull_mesh, truth_mesh, lights, names) -> dict:
    """Scores for one frame and every light.

    Args:
        cnn: a :class:`studio.pipeline.cnn_stage.CnnFrame`, or None without a CNN.
        hull_mesh: ((V, 3) world, (F, 3)) or None when the hull failed on this frame.
        truth_mesh: ((V, 3) world, (F, 3)) or None without truth.
        lights: (K, 3) world; names: K light names.
    """
    row: dict = {}
    for k, (L, name) in enumerate(zip(lights, names)):
        if cnn is None:
            continue
        frame = cnn.frame
        pred = cnn.shadows[k]
        refs = {"hull": hull_mesh, "truth": truth_mesh}
        shadows = {key: canonical_shadow(m[0], m[1], frame, L) for key, m in refs.items() if m is not None}
        for key, ref in shadows.items():
            row[f"{name}/cnn_vs_{key}_iou"] = float(iou(pred, ref))
            row[f"{name}/cnn_vs_{key}_dice"] = float(dice(pred, ref))
        if "hull" in shadows and "truth" in shadows:
            row[f"{name}/hull_vs_truth_iou"] = float(iou(shadows["hull"], shadows["truth"]))
    return row


def root_errors(g, h, truth_g, truth_h, prefix: str) -> dict:
    """g error in cm and h error in % of a method against the truth."""
    return {f"{prefix}_g_err_cm": float(100 * np.linalg.norm(np.asarray(g) - truth_g)),
            f"{prefix}_h_err_pct": float(100 * abs(h - truth_h) / truth_h)}
