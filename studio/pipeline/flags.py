"""Failure flags: the frames and methods of a ``studio process`` run that are likely wrong, and why.

Per frame, :func:`frame_features` measures what the rules read (internal world):

- from the hull stage's record (:func:`studio.pipeline.hull_stage.camera_diagnostics`): ``seeing``,
  the hull cameras whose mask holds the whole subject; ``directions``, the distinct silhouette
  directions among them; ``coverage_min``, the smallest fraction of a camera's mask that the hull
  covers, and that camera;
- from the monocular camera's input (:mod:`studio.canonical.ood`): the CNN input's distance from the
  training masks in the shape descriptor space, a light outside the training range, and a lowest
  mask pixel that is probably not a foot;
- ``g_speed``: how fast the CNN's g moved since the previous frame (m/s);
- per method, its mean IoU against the hull over the lights (``vs_hull``); per light, the
  camera-light angle theta.

Each :class:`Rule` marks some methods on a frame when its feature passes its threshold. The
thresholds are chosen from the ``studio stress`` sweeps (docs/stress.md says how; each rule's
``source`` quotes the measurement). A monocular method is marked as disagreeing with the hull only
where no hull rule fired on the frame: an unreliable hull is no evidence against it.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from reports.metrics import defined_mean
from studio.pipeline.cnn_stage import Prediction
from studio.pipeline.hull_stage import HullFrame
from studio.pipeline.scene import Scene

CNN_METHODS = ("cnn",)  # and every cnn_<temporal> method: they read the same input


@dataclass(frozen=True)
class Rule:
    """One failure flag.

    Attributes:
        name: its key in scores.json (e.g. ``few_cameras``).
        target: the methods it marks: ``hull``; ``monocular`` (every method from the one camera);
            ``cnn`` (the CNN and its temporal variants: the same network on the same input);
            ``cnn_frame`` (the methods on the CNN's own canonical frame, its raw g and h: the CNN and
            the baselines, not the temporal variants, whose root is smoothed); or a method's name.
        text: what it means, for the report (``{t}`` is the threshold).
        threshold: the value the feature is compared with.
        source: where the threshold came from.
    """

    name: str
    target: str
    text: str
    threshold: float | None
    source: str


RULES = (
    Rule("few_cameras", "hull", "the hull is unreliable: fewer than {t:g} hull cameras see the whole subject", 4,
         "the full stress dropout sweep: IoU 0.92 with 4 cameras, 0.72 with 3"),
    Rule("few_directions", "hull", "phantom volume is likely: fewer than {t:g} distinct silhouette directions", 4,
         "the stress dropout sweep (4 directions 0.92, 3 0.72); docs/bench/recon.md: an even ring of 4 "
         "(2 directions) scores 0.81-0.85"),
    Rule("camera_disagrees", "hull", "the cameras disagree: the hull covers less than {t:.0%} of one camera's mask",
         0.85, "the full stress run on the demo (1,596 hull frames): recall 0.88 at catching hull IoU < 0.5, "
               "precision 0.17 (one camera 1 degree off already lowers its coverage to 0.77, and names it, while "
               "the hull keeps IoU 0.94)"),
    Rule("unusual_shape", "cnn", "the CNN's input is unlike its training masks (shape distance over {t:.1f}); with "
         "--fallback inflated (the default) the frame got baseline (b)'s shadows instead", None,
         "the 99th percentile of the training masks' distances (studio/weights/*.ood.json)"),
    Rule("light_range", "cnn", "a light outside the CNN's training range", None,
         "paper App. C ranges (studio.canonical.light_sampling)"),
    Rule("root_doubt", "cnn_frame", "the lowest mask pixel is probably not a foot, so g is doubtful", None,
         "studio.canonical.ood.root_doubt"),
    Rule("g_jump", "cnn_frame", "g jumps faster than {t:g} m/s between frames", 3.0,
         "a walking subject's root moves under 2 m/s; the feet estimate's switches jump further"),
    Rule("disagrees_with_hull", "monocular", "IoU against the hull below {t:g}", 0.55,
         "studio bench flags on 4 synthetic sequences (8- and 6-camera hulls): IoU against the hull "
         "tracks IoU against the truth (correlation 0.999); 0.55 leaves a margin for the hull's own error"),
    Rule("theta_side_light", "baseline_a", "baseline (a) with a light {t:g} deg or more round from the camera "
         "(and as far from its back)", 50.0,
         "the full stress theta sweep (10 deg bins): baseline (a) below IoU 0.5 from 55 to 125 deg"),
)


def rule_text(rule: Rule, threshold=None) -> str:
    t = rule.threshold if threshold is None else threshold
    return rule.text.format(t=t) if t is not None else rule.text.replace(" over {t:.1f}", "")


def _targets(rule: Rule, methods: list[str]) -> list[str]:
    if rule.target == "hull":
        return ["hull"]
    if rule.target == "monocular":
        return [m for m in methods if m != "hull"]
    if rule.target == "cnn":
        return [m for m in methods if m == "cnn" or m.startswith("cnn_")]
    if rule.target == "cnn_frame":
        return [m for m in methods if m == "cnn" or m.startswith("baseline")]
    return [m for m in methods if m == rule.target]


def _theta(scene: Scene, p: Prediction) -> list[float]:
    from studio.canonical.illumination import light_geometry

    cam = scene.seq.rig[scene.mono]
    return [light_geometry(L, cam.center, p.canonical.center, scene.up).theta for L in scene.light_positions]


def frame_features(scene: Scene, hulls: dict[int, HullFrame], preds: dict[int, dict[str, Prediction]],
                   rows: list[dict], weights: Path | None = None) -> dict[int, dict]:
    """frame -> the features the rules read (module docstring); ``weights``: the CNN's checkpoint."""
    feats, prev = {}, None
    by_frame = {r["frame"]: r for r in rows}
    for f in scene.frames:
        d: dict = {}
        hf = hulls.get(f)
        if hf is not None and "coverage" in hf.record:
            cover = {n: v for n, v in hf.record["coverage"].items() if v == v}
            worst = min(cover, key=cover.get) if cover else None
            d.update(seeing=hf.record["seeing"], directions=hf.record["directions"],
                     coverage_min=cover.get(worst, np.nan), worst_camera=worst)
        p = preds.get(f, {})
        if "cnn" in p:
            d.update(input_checks(scene, f, p["cnn"], weights))
            d["theta"] = _theta(scene, p["cnn"])
            if prev is not None and "cnn" in preds.get(prev, {}):
                step = np.linalg.norm(p["cnn"].canonical.g - preds[prev]["cnn"].canonical.g)
                d["g_speed"] = float(step * scene.seq.fps / max(f - prev, 1))
        row = by_frame.get(f, {})
        d["vs_hull"] = {m: defined_mean([row.get(f"{l}/{m}_vs_hull_iou", np.nan) for l in scene.light_names])
                        for m in p}
        feats[f] = d
        prev = f
    return feats


@functools.lru_cache(maxsize=4)
def shape_model(weights: Path | None):
    """The mask shape statistics shipped beside ``weights`` (:class:`studio.canonical.ood.MaskShapeModel`),
    or None where there are none (the shape rule then stays silent)."""
    from studio.canonical.ood import MaskShapeModel

    return MaskShapeModel.beside(weights) if weights is not None else None


def input_checks(scene: Scene, f: int, cnn: Prediction, weights: Path | None = None) -> dict:
    """The monocular input's checks of frame ``f`` (:mod:`studio.canonical.ood`): ``shape_distance`` (with
    the CNN ``weights``' statistics), ``light_range`` and ``root_doubt`` (a reason, or None)."""
    from studio.canonical.canonicalize import canonical_mask
    from studio.canonical.ood import light_in_range, root_doubt

    cam, mask = scene.seq.rig[scene.mono], scene.seq.mask(scene.mono, f)
    model = shape_model(weights)
    out = {"shape_distance": model.distance(canonical_mask(mask, cam, cnn.canonical)) if model else np.nan,
           "shape_threshold": model.threshold if model else np.nan}
    reasons = [r for L in scene.light_positions if (r := light_in_range(cnn.canonical, L, scene.floor))]
    out["light_range"] = reasons[0] if reasons else None
    out["root_doubt"] = root_doubt(mask, cam, scene.floor, scene.up)
    return out


def fired(rule: Rule, d: dict, method: str) -> str | None:
    """Why ``rule`` marks ``method`` on a frame with features ``d``, or None."""
    t = rule.threshold
    if rule.name == "few_cameras" and d.get("seeing", t) < t:
        return f"{d['seeing']} camera(s) see the whole subject"
    if rule.name == "few_directions" and d.get("directions", t) < t:
        return f"{d['directions']} silhouette direction(s)"
    if rule.name == "camera_disagrees" and d.get("coverage_min", 1.0) < t:
        return f"camera {d['worst_camera']} disagrees most: the hull covers {d['coverage_min']:.0%} of its mask"
    if rule.name == "unusual_shape" and d.get("shape_distance", 0) > d.get("shape_threshold", np.inf):
        return f"shape distance {d['shape_distance']:.1f} (training: under {d['shape_threshold']:.1f})"
    if rule.name in ("light_range", "root_doubt") and d.get(rule.name):
        return d[rule.name]
    if rule.name == "g_jump" and d.get("g_speed", 0) > t:
        return f"g moved at {d['g_speed']:.1f} m/s"
    if rule.name == "disagrees_with_hull" and d.get("vs_hull", {}).get(method, 1.0) < t:
        return f"IoU {d['vs_hull'][method]:.2f} against the hull"
    if rule.name == "theta_side_light":
        side = [th for th in d.get("theta", []) if t <= th <= 180 - t]
        if side:
            return f"theta {side[0]:.0f} deg"
    return None


def flag_frames(scene: Scene, feats: dict[int, dict], methods: list[str], rules=RULES) -> list[dict]:
    """``[{frame, method, flags: [{flag, why}]}]`` for every frame and method that a rule marks."""
    out = []
    for f in scene.frames:
        d = feats.get(f, {})
        marks: dict[str, list[dict]] = {}
        for rule in rules:
            for m in _targets(rule, methods):
                why = fired(rule, d, m)
                if why:
                    marks.setdefault(m, []).append({"flag": rule.name, "why": why})
        if "hull" in marks:  # an unreliable hull is no evidence against the other methods
            for m, fl in marks.items():
                fl[:] = [x for x in fl if x["flag"] != "disagrees_with_hull"]
        out += [{"frame": f, "method": m, "flags": fl} for m, fl in marks.items() if fl]
    return out


def frame_iou(row: dict, method: str, ref: str, lights: list[str]) -> float:
    """``method``'s IoU against ``ref`` on a frame's row: the mean over the lights (NaN if undefined);
    the hull's own against the truth is ``hull_vs_truth``."""
    key = "hull_vs_truth_iou" if method == "hull" else f"{method}_vs_{ref}_iou"
    return defined_mean([row.get(f"{l}/{key}", np.nan) for l in lights])


def precision_recall(summary: dict, flagged: list[dict], limit: float = 0.5, rules=RULES) -> dict:
    """method -> flag (and ``any``) -> {precision, recall, flagged, bad, hits, frames}: how well the flags
    catch the frames whose IoU against the truth is below ``limit`` (``bad``; ``hits``: flagged and bad;
    precision and recall None where undefined); {} without a truth."""
    if not any(k.endswith("_vs_truth_iou") for k in summary["means"]):
        return {}
    lights = summary["light_names"]
    out = {}
    for m in ["hull"] + list(summary["methods"]):
        ious = {r["frame"]: frame_iou(r, m, "truth", lights) for r in summary["frames"]}
        bad = {f for f, v in ious.items() if v == v and v < limit}
        scored = {f for f, v in ious.items() if v == v}
        mine = [x for x in flagged if x["method"] == m and x["frame"] in scored]
        per = {}
        for name in [r.name for r in rules if m in _targets(r, [m])] + ["any"]:
            hit = {x["frame"] for x in mine if name == "any" or any(fl["flag"] == name for fl in x["flags"])}
            per[name] = {"precision": len(hit & bad) / len(hit) if hit else None,
                         "recall": len(hit & bad) / len(bad) if bad else None, "flagged": len(hit), "bad": len(bad),
                         "hits": len(hit & bad), "frames": len(scored)}
        out[m] = per
    return out


def suggestions(summary: dict, flagged: list[dict], min_gain: float = 0.02, min_frames: int = 2) -> list[str]:
    """Where another monocular method scored better on the frames a flag marks (baseline (b) for a body
    unlike the training ones, say): one line per (flag, method), measured against the truth, or against
    the hull for a monocular method's flag. The hull is never suggested: where it is available and
    reliable it is the reference."""
    from studio.pipeline.scores import reference_name

    ref, lights = reference_name(summary), summary["light_names"]
    rows = {r["frame"]: r for r in summary["frames"]}
    others = [m for m in summary["methods"] if m != "cnn_track"]  # the track is a step of the temporal methods
    groups: dict[tuple[str, str], list[int]] = {}
    for x in flagged:
        if x["method"] in ("hull", "cnn") or x["method"].startswith("baseline"):  # not each temporal variant
            for fl in x["flags"]:
                groups.setdefault((fl["flag"], x["method"]), []).append(x["frame"])
    out = []
    for (flag, m), frames in sorted(groups.items()):
        if len(frames) < min_frames or (m == "hull" and ref != "truth"):
            continue
        mean = {a: defined_mean([frame_iou(rows[f], a, ref, lights) for f in frames]) for a in set(others) | {m}}
        if not np.isfinite(mean.get(m, np.nan)):
            continue
        best = max((a for a in others if a != m and np.isfinite(mean[a])), key=mean.get, default=None)
        if best is not None and mean[best] - mean[m] >= min_gain:
            out.append(f"on the {len(frames)} frames where {m} is flagged {flag}, {best} scored IoU {mean[best]:.3f} "
                       f"against {m}'s {mean[m]:.3f} (against the {ref}): prefer {best} there")
    return out


def failure_flags(scene: Scene, hulls: dict[int, HullFrame], preds: dict[int, dict[str, Prediction]],
                  summary: dict, weights: Path | None = None) -> dict:
    """scores.json's ``failure_flags``, and ``<method>_flags`` in every frame's row (module docstring);
    ``weights``: the CNN's checkpoint (its mask shape statistics lie beside it)."""
    methods = ["hull"] + list(summary["methods"])
    feats = frame_features(scene, hulls, preds, summary["frames"], weights)
    flagged = flag_frames(scene, feats, methods)
    by_frame: dict[int, dict[str, str]] = {}
    for x in flagged:
        by_frame.setdefault(x["frame"], {})[f"{x['method']}_flags"] = ";".join(fl["flag"] for fl in x["flags"])
    for r in summary["frames"]:
        r.update(by_frame.get(r["frame"], {}))
    counts = {m: {} for m in methods}
    for x in flagged:
        for fl in x["flags"]:
            counts[x["method"]][fl["flag"]] = counts[x["method"]].get(fl["flag"], 0) + 1
    threshold = next((d["shape_threshold"] for d in feats.values() if "shape_threshold" in d), None)
    rules = [{"flag": r.name, "marks": r.target, "rule": rule_text(r, threshold if r.name == "unusual_shape" else None),
              "threshold": threshold if r.name == "unusual_shape" else r.threshold, "source": r.source} for r in RULES]
    return {"rules": rules, "frames": flagged,
            "frames_flagged": {m: len({x["frame"] for x in flagged if x["method"] == m}) for m in methods},
            "counts": counts, "precision_recall": precision_recall(summary, flagged),
            "suggestions": suggestions(summary, flagged)}


def console_line(flags: dict, n_frames: int) -> str | None:
    """One grouped line: per method, how many frames are flagged and by what."""
    parts = [f"{m} on {n} of {n_frames} frames ({', '.join(f'{k} {v}' for k, v in flags['counts'][m].items())})"
             for m, n in flags["frames_flagged"].items() if n]
    return ("likely wrong: " + "; ".join(parts) + " (report.html, scores.json failure_flags)") if parts else None
