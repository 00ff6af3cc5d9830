"""How good is a hull? Score one frame's hull against the true mesh of a synthetic sequence.

- Canonical shadows: for each light, the hull mesh's canonical shadow and the true mesh's
  are rasterised on the hull's canonical plane (same L, O, s, N; docs/design.md "Metrics"), and
  compared by IoU. ``missed`` is the share of the true shadow the hull's misses (the hull
  should contain the subject, so this measures discretisation and smoothing); ``extra``
  is the hull's shadow outside the true one, as a share of the true shadow (the phantom
  volume a visual hull cannot carve away with these cameras).
- g and h against the truth's (truth/subject.json; :mod:`recon.subject` has the definitions).

Lights follow the paper's App. C (:func:`studio.canonical.light_sampling.appc_lights`): a
point light 2-5 m from the hip horizontally, 1.75-3.5 m above the floor, at a uniform azimuth.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from calib.camera import Camera
from calib.plane import Plane
from calib.virtual import CanonicalFrame
from recon.frame import HullOptions, reconstruct_frame
from recon.shadow import canonical_shadow
from reports.metrics import iou as mask_iou
from reports.metrics import defined_mean, root_errors

ELEVATION_BINS = (0.0, 20.0, 30.0, 90.0)


@dataclass(frozen=True)
class FrameScore:
    """Attributes:
        iou, missed, extra: (L,) float per light (see the module docstring; IoU NaN where
            neither shadow has a texel).
        elevation: (L,) float, degrees: each light's elevation seen from the body centre O.
        g_err_cm, h_err_pct: :func:`reports.metrics.root_errors` of the hull's g and h.
        ms: the hull's stage timings.
    """

    iou: np.ndarray
    missed: np.ndarray
    extra: np.ndarray
    elevation: np.ndarray
    g_err_cm: float
    h_err_pct: float
    ms: dict


def shadow_scores(mesh, truth_vertices, truth_faces, frame: CanonicalFrame, lights):
    """Hull mesh vs (V, 3) world true mesh, (L, 3) world lights -> (iou, missed, extra), each (L,)."""
    out = []
    for L in np.asarray(lights, float).reshape(-1, 3):
        a = canonical_shadow(mesh.vertices, mesh.faces, frame, L)
        b = canonical_shadow(truth_vertices, truth_faces, frame, L)
        n = max(1, int(b.sum()))
        out.append((mask_iou(a, b), (b & ~a).sum() / n, (a & ~b).sum() / n))
    return tuple(np.array(c, float) for c in zip(*out))


OVERLAY_COLOURS = {"both": (255, 255, 255), "extra": (230, 40, 40), "missed": (40, 90, 255)}


def shadow_overlay(mesh, truth_vertices, truth_faces, frame: CanonicalFrame, light) -> np.ndarray:
    """(N, N, 3) uint8 RGB: the hull's and the true canonical shadow for one light (3,) world, in
    ``OVERLAY_COLOURS``: white where both are, red where only the hull is (``extra``), blue where only
    the truth is (``missed``)."""
    a = canonical_shadow(mesh.vertices, mesh.faces, frame, light)
    b = canonical_shadow(truth_vertices, truth_faces, frame, light)
    img = np.zeros(a.shape + (3,), np.uint8)
    for key, sel in (("both", a & b), ("extra", a & ~b), ("missed", b & ~a)):
        img[sel] = OVERLAY_COLOURS[key]
    return img


def score_frame(cameras: list[Camera], masks, floor: Plane, truth_vertices, truth_faces, truth_g, truth_h: float,
                lights, options: HullOptions = HullOptions(), texture_n: int = 128) -> FrameScore:
    """Reconstruct one frame from ``masks`` and score it against the truth (see the module docstring)."""
    r = reconstruct_frame(cameras, masks, floor, options)
    frame = CanonicalFrame(r.g, r.h, n=texture_n, up=floor.normal)
    iou, missed, extra = shadow_scores(r.mesh, truth_vertices, truth_faces, frame, lights)
    d = np.asarray(lights, float).reshape(-1, 3) - frame.center
    elevation = np.degrees(np.arcsin(np.clip(d @ floor.normal / np.linalg.norm(d, axis=1), -1, 1)))
    err = root_errors(r.g, r.h, truth_g, truth_h, floor.normal)
    return FrameScore(iou, missed, extra, elevation, err["g_err_cm"], err["h_err_pct"], r.ms)


def summarize(scores: list[FrameScore]) -> dict:
    """Frame scores -> one JSON-ready row: means (over the defined IoUs), extremes and the IoU per
    light-elevation bin."""
    iou = np.concatenate([s.iou for s in scores])
    el = np.concatenate([s.elevation for s in scores])
    g = np.array([s.g_err_cm for s in scores])
    h = np.array([s.h_err_pct for s in scores])
    frame_iou = np.array([defined_mean(s.iou) for s in scores])
    bins = {}
    for lo, hi in zip(ELEVATION_BINS[:-1], ELEVATION_BINS[1:]):
        sel = (el >= lo) & (el < hi)
        bins[f"{lo:g}-{hi:g}"] = {"lights": int(sel.sum()), "iou_mean": defined_mean(iou[sel]) if sel.any() else None}
    return {"frames": len(scores), "lights": int(len(iou)), "shadow_iou_mean": defined_mean(iou),
            "shadow_iou_frame_min": float(np.nanmin(frame_iou)), "shadow_iou_light_min": float(np.nanmin(iou)),
            "shadow_missed_mean": float(np.mean(np.concatenate([s.missed for s in scores]))),
            "shadow_extra_mean": float(np.mean(np.concatenate([s.extra for s in scores]))),
            "iou_by_light_elevation_deg": bins,
            "g_err_cm_mean": float(g.mean()), "g_err_cm_median": float(np.median(g)),
            "g_err_cm_max": float(g.max()), "g_within_3cm": float(np.mean(g <= 3.0)),
            "h_err_pct_mean": float(h.mean()), "h_err_pct_max": float(h.max()),
            "per_frame": {"shadow_iou": np.round(frame_iou, 4).tolist(), "g_err_cm": np.round(g, 1).tolist()},
            "ms_median": {k: float(np.median([s.ms[k] for s in scores])) for k in scores[0].ms}}
