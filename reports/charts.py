"""Matplotlib for charts written to files: the headless backend, atomic PNG saves, and the charts.

- :func:`theta_chart`: a score by camera-light angle bin (Dice by theta bin), +-std bands.
- :func:`series_chart`: a score over frames, one line per method (IoU, flicker).
- :func:`pareto_chart` and :func:`pareto_front`: speed against accuracy.
- :func:`sweep_chart`: a score and an error against a perturbation's size, one line per method.
- :func:`precision_recall_chart`: grouped bars of precision and recall per (method, flag).
"""

from __future__ import annotations

from pathlib import Path

from calib.fileio import atomic_path


def pyplot():
    """``matplotlib.pyplot`` on the non-interactive Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path, dpi: int = 110) -> Path:
    """Write ``fig`` to ``path`` as PNG atomically (overwriting), then close it."""
    plt = pyplot()
    with atomic_path(path, force=True) as tmp:
        fig.savefig(tmp, dpi=dpi, format="png")
    plt.close(fig)
    return Path(path)


def theta_chart(centres, series: dict, path, ylabel: str, title: str | None = None) -> Path:
    """Score against the camera-light angle: one line with a +-std band per method.

    centres: (B,) bin centres in degrees; series: method -> ((B,) mean, (B,) std) (NaN: no data).
    """
    import numpy as np

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for name, (mean, std) in series.items():
        mean, std = np.asarray(mean, float), np.asarray(std, float)
        ax.plot(centres, mean, marker="o", label=name)
        ax.fill_between(centres, mean - std, mean + std, alpha=0.2)
    ax.set(xlabel="camera-light angle theta (deg)", ylabel=ylabel, xlim=(0, 180), ylim=(0, 1))
    if title:
        ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    return save_figure(fig, path, dpi=120)


def series_chart(x, series: dict, path, ylabel: str, title: str | None = None, xlabel: str = "frame",
                 ylim=None) -> Path:
    """One line per method over frames (IoU over frames, flicker over frames, ...).

    x: (F,) frame numbers; series: method -> (F,) values (NaN or None: undefined, drawn as a
    gap). ylim: (lo, hi) or None for automatic.
    """
    import numpy as np

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 3.5))
    x = np.asarray(x, float)
    for name, values in series.items():
        v = np.array([np.nan if e is None else e for e in values], float)
        if v.shape != x.shape:
            raise ValueError(f"series {name!r} has {v.size} values for {x.size} frames")
        ax.plot(x, v, marker="." if x.size <= 60 else None, label=str(name))
    ax.set(xlabel=xlabel, ylabel=ylabel)
    if ylim is not None:
        ax.set_ylim(*ylim)
    if title:
        ax.set_title(title)
    ax.grid(alpha=0.3)
    if series:
        ax.legend(fontsize="small")
    fig.tight_layout()
    return save_figure(fig, path, dpi=110)


def pareto_front(points, time_key: str = "seconds_per_frame", score_key: str = "score",
                 higher_is_better: bool = True) -> list[int]:
    """Indices of the points on the Pareto front (least time, best score), by increasing time.

    A point is on the front unless another point is at least as fast and at least as good,
    and strictly better in one of the two. Points whose time or score is missing, NaN or
    whose time is not positive are left out. Of exact duplicates, the first is kept.
    """
    import math

    ok = []
    for i, p in enumerate(points):
        t, s = p.get(time_key), p.get(score_key)
        if t is None or s is None or not (math.isfinite(t) and math.isfinite(s)) or t <= 0:
            continue
        ok.append((float(t), float(s) if higher_is_better else -float(s), i))
    ok.sort(key=lambda e: (e[0], -e[1], e[2]))  # fastest first; at equal time, best first
    front, best = [], -math.inf
    for t, s, i in ok:
        if s > best:
            front.append(i)
            best = s
    return front


def pareto_chart(points, path, title: str | None = None, higher_is_better: bool | dict = True) -> Path:
    """Speed against accuracy: log time per frame (x) against score (y), the Pareto front marked.

    points: dicts ``{label, group, seconds_per_frame, score, score_name?}``. One panel per
    distinct ``score_name`` (default "mean IoU"), each with its own front (a step line
    through the highlighted front points). ``group`` gives the colour (e.g. "hull", "cnn",
    "baseline", "render"). ``higher_is_better``: bool, or score_name -> bool (e.g.
    ``{"error to Cycles final": False}``).
    """
    import numpy as np

    plt = pyplot()
    names = list(dict.fromkeys(p.get("score_name") or "mean IoU" for p in points)) or ["mean IoU"]
    groups = list(dict.fromkeys(str(p.get("group", "")) for p in points))
    colours = {g: plt.cm.tab10(i % 10) for i, g in enumerate(groups)}
    fig, axes = plt.subplots(1, len(names), figsize=(7.5 * len(names), 4.5), squeeze=False)
    for ax, name in zip(axes[0], names):
        sub = [p for p in points if (p.get("score_name") or "mean IoU") == name]
        hib = higher_is_better.get(name, True) if isinstance(higher_is_better, dict) else higher_is_better
        front = pareto_front(sub, higher_is_better=hib)
        for g in groups:
            mine = [p for p in sub if str(p.get("group", "")) == g]
            if mine:
                ax.scatter([p["seconds_per_frame"] for p in mine], [p["score"] for p in mine], s=30,
                           color=colours[g], label=g or None, zorder=3)
        for p in sub:
            t, s = p.get("seconds_per_frame"), p.get("score")
            if t is not None and s is not None and np.isfinite(t) and np.isfinite(s) and t > 0:
                ax.annotate(str(p.get("label", "")), (t, s), textcoords="offset points", xytext=(4, 4),
                            fontsize=7)
        if front:
            ft = [sub[i]["seconds_per_frame"] for i in front]
            fs = [sub[i]["score"] for i in front]
            ax.step(ft, fs, where="post", color="k", lw=1.2, alpha=0.7, label="Pareto front", zorder=2)
            ax.scatter(ft, fs, s=110, facecolors="none", edgecolors="k", lw=1.5, zorder=4)
        ax.set_xscale("log")
        ax.set(xlabel="time per frame (s, log scale)", ylabel=name + ("" if hib else " (lower is better)"))
        ax.grid(alpha=0.3, which="both")
        if groups and sub:
            ax.legend(fontsize="small")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return save_figure(fig, path, dpi=110)


def sweep_chart(x, iou: dict, error: dict, path, xlabel: str, title: str | None = None, labels=None,
                lines=(0.7, 0.5)) -> Path:
    """Two panels against a perturbation's size: IoU (with dashed lines at ``lines``) and temporal error.

    x: (L,) sizes; iou, error: method -> ((L,) mean, (L,) std) (NaN: undefined, drawn as a gap);
    labels: (L,) tick labels for a categorical axis (x is then 0 .. L-1), or None.
    """
    import numpy as np

    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    x = np.asarray(x, float)
    for ax, series, ylabel in ((axes[0], iou, "IoU @ 0.5"), (axes[1], error, "temporal error")):
        for name, (mean, std) in series.items():
            mean, std = np.asarray(mean, float), np.asarray(std, float)
            ax.plot(x, mean, marker="o", label=str(name))
            if np.isfinite(std).any():
                ax.fill_between(x, mean - std, mean + std, alpha=0.15)
        ax.set(xlabel=xlabel, ylabel=ylabel)
        ax.grid(alpha=0.3)
        if labels is not None:
            ax.set_xticks(x, [str(v) for v in labels], rotation=25, ha="right", fontsize=8)
    axes[0].set_ylim(0, 1)
    for v in lines:
        axes[0].axhline(v, color="k", lw=0.8, ls="--", alpha=0.5)
    if iou:
        axes[0].legend(fontsize="small")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return save_figure(fig, path, dpi=110)


def precision_recall_chart(rows, path, title: str | None = None) -> Path:
    """Bars of precision and recall, one group per row ``{"label", "precision", "recall"}`` (None: no bar)."""
    import numpy as np

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(max(6.0, 0.55 * len(rows) + 2), 4))
    x = np.arange(len(rows))
    for k, (key, dx) in enumerate((("precision", -0.2), ("recall", 0.2))):
        v = np.array([np.nan if r.get(key) is None else r[key] for r in rows], float)
        ax.bar(x + dx, np.nan_to_num(v), width=0.4, label=key, color=plt.cm.tab10(k))
    ax.set_xticks(x, [str(r["label"]) for r in rows], rotation=35, ha="right", fontsize=8)
    ax.set(ylim=(0, 1.05), ylabel="fraction")
    ax.axhline(0.8, color="k", lw=0.8, ls="--", alpha=0.5)
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize="small")
    if title:
        ax.set_title(title)
    fig.tight_layout()
    return save_figure(fig, path, dpi=110)
