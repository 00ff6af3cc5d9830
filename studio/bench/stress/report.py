"""The outputs of ``studio stress``: a chart per sweep, the failure table, failures.md and report.html.

**Failure points.** For each sweep and method, the levels whose mean IoU (over frames and lights,
a failed method counting 0) falls below :data:`LIMITS` 0.7 and 0.5, written as the runs of
consecutive levels (``"3 to 5"``), so that a sweep where a method fails in the middle (baseline (a)
near theta = 90 degrees) reads as such; ``"-"``: never.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from calib.fileio import write_text_atomic
from reports.charts import sweep_chart
from reports.html import write_report

LIMITS = (0.7, 0.5)
LABELS = {"hull": "hull", "cnn": "CNN", "cnn_temporal": "CNN + temporal", "baseline_a": "baseline (a)",
          "baseline_b": "baseline (b)"}


def _fmt(x: float) -> str:
    return f"{x:g}"


def below(sweep: dict, method: str, limit: float) -> str:
    """The levels of ``sweep`` where ``method``'s mean IoU is below ``limit``, as runs of consecutive
    levels (``"3 to 5, 9"``; the labels on a categorical sweep), or ``"-"``."""
    levels = sweep["levels"]
    bad = [i for i, lv in enumerate(levels) if lv["methods"][method]["iou"] is not None
           and lv["methods"][method]["iou"] < limit]  # None: undefined everywhere (nothing to compare)
    if not bad:
        return "-"
    if sweep["categorical"]:
        return ", ".join(levels[i]["label"] for i in bad)
    runs, start = [], bad[0]
    for a, b in zip(bad, bad[1:] + [None]):
        if b != a + 1:
            x0, x1 = _fmt(levels[start]["x"]), _fmt(levels[a]["x"])
            runs.append(x0 if start == a else f"{x0} to {x1}")
            start = b
    return ", ".join(runs)


def failure_table(doc: dict) -> list[dict]:
    """One row per sweep and method: clean IoU, worst IoU (and where), and where it falls below each limit."""
    rows = []
    for s in doc["sweeps"]:
        for m in s["methods"]:
            ious = [lv["methods"][m]["iou"] for lv in s["levels"]]
            finite = [(v, i) for i, v in enumerate(ious) if v is not None]
            worst, wi = min(finite) if finite else (None, None)
            clean = next((lv["methods"][m]["iou"] for lv in s["levels"] if lv["x"] == 0 and not s["categorical"]),
                         ious[0])
            rows.append({"sweep": s["name"], "method": LABELS.get(m, m), "axis": s["xlabel"], "clean": clean,
                         "worst": worst, "worst at": s["levels"][wi]["label"] if wi is not None else "-",
                         **{f"below {t}": below(s, m, t) for t in LIMITS}})
    return rows


def sweep_charts(doc: dict, out: Path) -> list[dict]:
    """``charts/<sweep>.png`` for every sweep: IoU and temporal error against the perturbation."""
    charts = []
    for s in doc["sweeps"]:
        lv = s["levels"]
        x = np.arange(len(lv)) if s["categorical"] else np.array([v["x"] for v in lv])

        def series(key, std_key=None):
            return {LABELS.get(m, m): (np.array([np.nan if v["methods"][m][key] is None else v["methods"][m][key]
                                                 for v in lv], float),
                                       np.array([np.nan if std_key is None or v["methods"][m][std_key] is None
                                                 else v["methods"][m][std_key] for v in lv], float))
                    for m in s["methods"]}

        path = out / "charts" / f"{s['name']}.png"
        sweep_chart(x, series("iou", "iou_std"), series("temporal_err"), path, s["xlabel"],
                    f"{s['title']}: IoU against the {doc['reference']}",
                    labels=[v["label"] for v in lv] if s["categorical"] else None, lines=LIMITS)
        charts.append({"src": f"charts/{s['name']}.png", "caption": s["title"]})
    return charts


def markdown(doc: dict, rows: list[dict]) -> str:
    """failures.md: how the run was made, and the failure table."""
    head = ["sweep", "method", "clean", "worst", "worst at"] + [f"below {t}" for t in LIMITS]
    lines = [f"# Where the methods fail: {doc['sequence']}", "",
             f"{'Quick' if doc['quick'] else 'Full'} run, frames {doc['frames'][0]}-{doc['frames'][-1]}, monocular camera "
             f"{doc['camera']}, {len(doc['hull_cameras'])} hull cameras, hull grid {doc['grid']}^3, scored against the "
             f"{doc['reference']}; {doc['seconds']:.0f} s. IoU is the mean over frames and lights; a method that "
             "gives nothing counts 0. `below 0.7` lists the levels (on the sweep's axis) where the mean IoU is "
             "below 0.7.", "", "Where each method's IoU falls below 0.5 ('-': never):", "", condensed(doc), "",
             "Every sweep and method:", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [r["sweep"], r["method"]] + [("-" if r[k] is None else f"{r[k]:.3f}") for k in ("clean", "worst")]
        cells += [r["worst at"]] + [r[f"below {t}"] for t in LIMITS]
        lines.append("| " + " | ".join(cells) + " |")
    axes = sorted({(s["name"], s["xlabel"]) for s in doc["sweeps"]})
    lines += ["", "Axes: " + "; ".join(f"{n}: {a}" for n, a in axes) + "."]
    return "\n".join(lines) + "\n"


def hull_flag_check(doc: dict, limits=LIMITS) -> list[dict]:
    """How the hull's failure flags (:data:`studio.pipeline.flags.RULES`) catch the sweep levels' hull frames
    whose IoU is below each of ``limits``: precision, recall, flagged and bad, over every hull row."""
    from studio.pipeline.flags import RULES, fired

    rows = [r for s in doc["sweeps"] for lv in s["levels"] for r in lv["rows"]
            if r["method"] == "hull" and "seeing" in r]
    out = []
    for rule in [r for r in RULES if r.target == "hull"] + [None]:
        hit = [r for r in rows if (any(fired(q, r, "hull") for q in RULES if q.target == "hull") if rule is None
                                   else fired(rule, r, "hull"))]
        for t in limits:
            bad = [r for r in rows if r["iou"] is not None and r["iou"] < t]
            both = [r for r in hit if r["iou"] is not None and r["iou"] < t]
            out.append({"flag": rule.name if rule else "any", "threshold": rule.threshold if rule else None,
                        "IoU below": t, "precision": len(both) / len(hit) if hit else None,
                        "recall": len(both) / len(bad) if bad else None, "flagged": len(hit), "bad": len(bad),
                        "rows": len(rows)})
    return out


def condensed(doc: dict, limit: float = 0.5) -> str:
    """A markdown table: one row per sweep, one column per method, where its mean IoU falls below ``limit``
    (with the sweep's axis; blank where the sweep does not touch the method)."""
    methods = [m for m in LABELS if any(m in s["methods"] for s in doc["sweeps"])]
    lines = ["| sweep (axis) | " + " | ".join(LABELS[m] for m in methods) + " |", "|---" * (len(methods) + 1) + "|"]
    for s in doc["sweeps"]:
        cells = [below(s, m, limit) if m in s["methods"] else "" for m in methods]
        lines.append(f"| {s['name']} ({s['xlabel']}) | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def stability_section(doc: dict, rows: list[dict], charts: list[dict]) -> dict:
    """The report's "Stability" section: the failure table and one chart per sweep."""
    return {"id": "stability", "heading": "Stability",
            "text": [f"Each sweep perturbs one input of {Path(doc['sequence']).name} and scores every method's "
                     f"canonical shadow against the {doc['reference']} (IoU at 0.5, the mean over frames and lights; "
                     "a method that gives nothing counts 0). The table lists where each method falls below "
                     "IoU 0.7 and 0.5, on the sweep's axis."],
            "table": {"rows": rows, "columns": ["sweep", "method", "axis", "clean", "worst", "worst at",
                                                "below 0.7", "below 0.5"]},
            "charts": charts}


def write_outputs(doc: dict, out: Path, t0: float | None = None) -> None:
    """Charts, failures.md and report.html into ``out``; the failure table, the hull flags' check and (from
    ``t0``, a ``time.perf_counter()``) the seconds of the whole run, charts included, into ``doc``."""
    import time

    rows = failure_table(doc)
    doc["failures"] = rows
    doc["hull_flags"] = hull_flag_check(doc)
    charts = sweep_charts(doc, out)
    if t0 is not None:
        doc["seconds"] = round(time.perf_counter() - t0, 1)
    write_text_atomic(out / "failures.md", markdown(doc, rows), force=True)
    write_report(out, {"title": f"studio stress: {Path(doc['sequence']).name}", "subtitle": doc["sequence"],
                       "summary": {"frames": f"{doc['frames'][0]}-{doc['frames'][-1]}", "monocular camera": doc["camera"],
                                   "hull cameras": len(doc["hull_cameras"]), "hull grid": doc["grid"],
                                   "reference": doc["reference"], "quick": doc["quick"], "seconds": doc["seconds"]},
                       "sections": [stability_section(doc, rows, charts),
                                    {"id": "hull-flags", "heading": "The hull's failure flags on the sweeps",
                                     "text": ["Every hull frame of every level: how often the flags of studio process "
                                              "(studio.pipeline.flags) fire where the hull's IoU is below 0.7 or 0.5."],
                                     "table": {"rows": doc["hull_flags"]}}]})
