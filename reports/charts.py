"""Matplotlib for charts written to files: the headless backend, atomic PNG saves, a theta chart."""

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
