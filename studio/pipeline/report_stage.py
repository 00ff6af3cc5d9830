"""The report stage: videos, charts and ``report.html`` from the stages' in-memory results.

- ``video/side_by_side.mp4``: per frame, input (RGB or mask) | hull | CNN | CNN + best temporal
  renders, each with its canonical IoU drawn on (:class:`SideBySide`, from the render stage's composites,
  read one frame at a time, so a long sequence's video costs no memory);
- ``video/canonical.mp4``: per frame, the reference's canonical shadow and each method's,
  coloured by error against it (white both, red missed, cyan spurious);
- ``charts/``: IoU over frames, flicker over frames, Dice by theta bin, speed against accuracy;
- ``report.html``: all of it with the per-frame table and the settings; it opens offline.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from reports.charts import pareto_chart, series_chart, theta_chart
from reports.html import write_report
from reports.metrics import binned_mean, defined_mean
from reports.overlay import error_overlay
from reports.video import panel_strip, write_video
from studio.canonical.illumination import light_geometry
from studio.pipeline.cnn_stage import Prediction
from studio.pipeline.scene import Scene
from studio.pipeline.scores import References, reference_name

VIDEO_HEIGHT = 240
REPORT_OUTPUTS = ("video", "charts", "report.html")  # what the report stage writes in OUT


def _iou(row: dict, light: str, method: str, ref: str) -> str:
    v = row.get(f"{light}/{method}_vs_{ref}_iou")
    return "IoU -" if v is None or v != v else f"IoU {v:.2f}"


class SideBySide:
    """The side-by-side video of the render stage's composites (``render/<variant>/000000.png``)."""

    PANELS = (("hull", "hull"), ("canonical", "CNN"), ("temporal", "CNN+temporal"))

    def __init__(self, scene: Scene, summary: dict, render_dir: Path, variants: list[str], frames: list[int]):
        self.scene, self.summary, self.render_dir = scene, summary, Path(render_dir)
        self.variants, self.frame_list = [v for v in variants if v != "none"], frames

    def _composites(self, f: int) -> dict[str, np.ndarray]:
        import cv2

        from studio.sequence.imagefile import read_image

        return {v: cv2.cvtColor(read_image(self.render_dir / v / f"{f:06d}.png", cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
                for v in self.variants}

    def strip(self, f: int) -> np.ndarray:
        """Frame ``f``'s video frame: input | hull | CNN | CNN + temporal, labelled, with IoUs."""
        images = self._composites(f)
        rows = {r["frame"]: r for r in self.summary["frames"]}
        scene, row, ref = self.scene, rows.get(f, {}), reference_name(self.summary)
        light = scene.light_names[0]
        rgb = scene.seq.image(scene.mono, f)
        first = rgb if rgb is not None else scene.seq.mask(scene.mono, f)
        panels, labels, texts = [first], ["input" if rgb is not None else "mask"], [scene.mono]
        best = self.summary.get("best_temporal")
        for variant, label in self.PANELS:
            if variant in images:
                method = {"hull": None, "canonical": "cnn", "temporal": best}[variant]
                panels.append(images[variant])
                labels.append(label if variant != "temporal" else f"{label} ({best})")
                texts.append(_iou(row, light, method, ref) if method else
                             (_iou(row, light, "hull", "truth") if ref == "truth" else ""))
        return panel_strip(panels, labels, texts, corner=f"frame {f}", height=VIDEO_HEIGHT)

    def write(self, path: Path) -> Path | None:
        if not self.frame_list:
            return None
        return write_video(path, (self.strip(f) for f in self.frame_list), fps=self.scene.seq.fps)


def canonical_video(scene: Scene, summary: dict, preds: dict[int, dict[str, Prediction]], refs: References,
                    path: Path) -> Path | None:
    """``canonical.mp4``: the reference, the CNN and the best temporal method on the CNN's planes (first light)."""
    ref, best = reference_name(summary), summary.get("best_temporal")
    methods = ["cnn"] + ([best] if best else [])
    rows = {r["frame"]: r for r in summary["frames"]}
    light = scene.light_names[0]
    frames = []
    for f in scene.frames:
        if f not in preds:
            continue
        truth = refs.on(ref, f, preds[f]["cnn"].canonical)
        if truth is None:
            continue
        panels = [truth[0]] + [error_overlay(preds[f][m].shadows[0], refs.on(ref, f, preds[f][m].canonical)[0])
                               for m in methods if m in preds[f]]
        labels = [ref] + [m for m in methods if m in preds[f]]
        texts = [""] + [_iou(rows.get(f, {}), light, m, ref) for m in methods if m in preds[f]]
        frames.append(panel_strip(panels, labels, texts, corner=f"frame {f}", height=VIDEO_HEIGHT))
    return write_video(path, frames, fps=scene.seq.fps) if frames else None


def charts(scene: Scene, summary: dict, preds: dict[int, dict[str, Prediction]], out: Path) -> list[dict]:
    """The report's charts (PNG files in ``out``); returns their {src, caption} entries."""
    rows, ref, light = summary["frames"], reference_name(summary), scene.light_names[0]
    x = [r["frame"] for r in rows]
    methods = summary["methods"]
    made = []
    iou = {m: [r.get(f"{light}/{m}_vs_{ref}_iou") for r in rows] for m in methods}
    made.append((series_chart(x, iou, out / "iou_over_frames.png", f"canonical IoU vs {ref}",
                              f"IoU over frames ({light})", ylim=(0, 1)), f"Canonical IoU against the {ref}."))
    fl = {m: [r.get(f"{light}/{m}_flicker") for r in rows] for m in methods}
    fl["hull"] = [r.get(f"{light}/hull_flicker") for r in rows]
    made.append((series_chart(x, fl, out / "flicker_over_frames.png", "flicker (1 - IoU of consecutive frames)",
                              f"Flicker over frames ({light}), on a common plane"), "Flicker per frame."))
    made.append((_theta_chart(scene, summary, preds, out / "dice_by_theta.png", ref), "Dice by camera-light angle."))
    made.append((pareto_chart(speed_accuracy_points(summary), out / "speed_accuracy.png",
                              title="Speed against accuracy"), "Time per frame against mean IoU; the front is marked."))
    return [{"src": str(p), "caption": c} for p, c in made]


def _theta_chart(scene, summary, preds, path, ref):
    """Dice by theta bin (the camera-light planar angle, 30-degree bins), per method."""
    cam = scene.seq.rig[scene.mono]
    edges = np.arange(0, 181, 30)
    rows = {r["frame"]: r for r in summary["frames"]}
    series = {}
    for m in summary["methods"]:
        theta, dice = [], []
        for f, by_method in preds.items():
            if m not in by_method:
                continue
            for name, L in zip(scene.light_names, scene.light_positions):
                theta.append(light_geometry(L, cam.center, by_method[m].canonical.center, scene.up).theta)
                dice.append(rows.get(f, {}).get(f"{name}/{m}_vs_{ref}_dice", np.nan))
        binned = binned_mean(dice, theta, edges)
        series[m] = (binned["mean"], binned["std"])
    return theta_chart(0.5 * (edges[1:] + edges[:-1]), series, path, f"Dice vs {ref}", "Dice by theta bin")


def speed_accuracy_points(summary: dict) -> list[dict]:
    """One point per method (time per frame, mean IoU against the reference), plus any sweep points."""
    ref, means, lights = reference_name(summary), summary["means"], summary["light_names"]

    def median_ms(key):  # the median: the first frame pays for warm-up
        v = [r[key] for r in summary["frames"] if isinstance(r.get(key), float)]
        return float(np.median(v)) if v else None

    def score(key):  # the mean over lights, NaN where never defined
        return defined_mean([means.get(f"{l}/{key}", np.nan) for l in lights])

    points = []
    for m in summary["methods"]:
        iou_m, ms = score(f"{m}_vs_{ref}_iou"), median_ms(f"{m}_ms")
        if iou_m == iou_m and ms:
            points.append({"label": m, "group": "temporal" if m.startswith("cnn_") else
                           ("baseline" if m.startswith("baseline") else "cnn"),
                           "seconds_per_frame": ms / 1e3, "score": iou_m})
    hull = score("hull_vs_truth_iou")
    if ref == "truth" and hull == hull and median_ms("hull_ms") and not summary.get("sweep"):
        points.append({"label": "hull", "group": "hull", "seconds_per_frame": median_ms("hull_ms") / 1e3,
                       "score": hull})
    return points + list(summary.get("sweep", []))


def table(summary: dict) -> dict:
    """The per-frame table: frame, each method's IoU per light, flicker, root errors, times."""
    ref = reference_name(summary)
    cols = ["frame"] + [f"{l}/{m}_vs_{ref}_iou" for l in summary["light_names"] for m in summary["methods"]]
    cols += [f"{l}/{m}_temporal_err" for l in summary["light_names"] for m in summary["methods"]]
    cols += [k for k in ("hull_g_err_cm", "cnn_g_err_cm", "hull_ms", "cnn_ms") if k in summary["means"]]
    return {"rows": summary["frames"], "columns": cols, "digits": 3}


def where_it_helps(summary: dict, k: int = 5) -> dict:
    """The frames where the best temporal method gains most IoU over the CNN, and where it loses most."""
    best, ref = summary.get("best_temporal"), reference_name(summary)
    if not best:
        return {}
    light = summary["light_names"][0]
    gain = [(r[f"{light}/{best}_vs_{ref}_iou"] - r[f"{light}/cnn_vs_{ref}_iou"], r["frame"]) for r in summary["frames"]
            if r.get(f"{light}/{best}_vs_{ref}_iou") is not None and r.get(f"{light}/cnn_vs_{ref}_iou") is not None]
    gain = [(g, f) for g, f in gain if g == g]
    gain.sort()
    text = lambda g: f"{best} IoU {'+' if g >= 0 else ''}{g:.3f} against the CNN"  # noqa: E731
    return {"helps": [{"frame": f, "text": text(g)} for g, f in reversed(gain[-k:]) if g > 0],
            "lags": [{"frame": f, "text": text(g)} for g, f in gain[:k] if g < 0]}


def flag_sections(summary: dict) -> list[dict]:
    """The report's "Failure flags" section (:mod:`studio.pipeline.flags`): the rules, the flagged frames,
    the suggestions and, on a synthetic sequence, how well each flag catches IoU < 0.5."""
    ff = summary.get("failure_flags")
    if not ff:
        return []
    text = [f"{r['flag']} ({r['marks']}): {r['rule']}. Threshold from: {r['source']}." for r in ff["rules"]]
    text += [f"Suggestion: {s}." for s in ff["suggestions"]]
    rows = [{"frame": x["frame"], "method": x["method"], "flags": ", ".join(f["flag"] for f in x["flags"]),
             "why": "; ".join(f["why"] for f in x["flags"])} for x in ff["frames"]]
    sections = [{"id": "failure-flags", "heading": "Failure flags", "text": text,
                 "table": {"rows": rows, "columns": ["frame", "method", "flags", "why"]}}]
    pr = [{"method": m, "flag": k, **v} for m, per in ff.get("precision_recall", {}).items() for k, v in per.items()]
    if pr:
        sections.append({"id": "flag-precision", "heading": "How well the flags catch IoU < 0.5",
                         "text": ["Against the truth: precision is the share of flagged frames whose IoU is below 0.5, "
                                  "recall the share of such frames that are flagged."],
                         "table": {"rows": pr, "columns": ["method", "flag", "precision", "recall", "flagged", "bad"]}})
    return sections


def write_outputs(scene: Scene, summary: dict, preds, refs: References, side: SideBySide | None, out: Path,
                  settings: dict, timings: dict) -> Path:
    """Videos, charts and report.html into ``out``; returns the report's path."""
    videos = []
    if side is not None and side.write(out / "video" / "side_by_side.mp4"):
        videos.append({"src": "video/side_by_side.mp4", "caption": "input | hull | CNN | CNN + temporal"})
    if preds and canonical_video(scene, summary, preds, refs, out / "video" / "canonical.mp4"):
        videos.append({"src": "video/canonical.mp4", "caption": "canonical shadows coloured by error "
                       "(white both, red missed, cyan spurious)"})
    chart_list = charts(scene, summary, preds, out / "charts") if preds else []
    context = {"title": f"studio: {scene.seq.root.name}", "subtitle": str(scene.seq.root),
               "summary": {"monocular camera": scene.mono, "hull cameras": ", ".join(scene.hull_cameras),
                           "frames": len(scene.frames), "lights": ", ".join(scene.light_names),
                           "floor": scene.floor_how, "best temporal method": summary.get("best_temporal") or "-"},
               "settings": settings, "stage_times": timings, "n_frames": len(scene.frames),
               "charts": [{"src": str(Path(c["src"]).relative_to(out)), "caption": c["caption"]} for c in chart_list],
               "videos": videos, "table": table(summary), "sections": flag_sections(summary),
               "where": where_it_helps(summary)}
    return write_report(out, context)
