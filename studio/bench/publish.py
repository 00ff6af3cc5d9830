"""The one place a bench writes its JSON and its chart (same name, .png), and the machine it ran on."""

from __future__ import annotations

import os
import platform
import sys
from pathlib import Path

from calib.fileio import write_json_atomic
from studio.console import info


def publish(out: Path, doc: dict, chart) -> dict:
    """Write ``doc`` to ``out`` and ``chart(doc["results"], png)`` beside it (same name, .png)."""
    out = Path(out)
    write_json_atomic(out, doc)
    chart(doc["results"], out.with_suffix(".png"))
    info(f"wrote {out} and {out.with_suffix('.png')}")
    return doc


def load_average() -> float | None:
    """The 1-minute load average (None where the OS has none)."""
    try:
        return float(os.getloadavg()[0])
    except (AttributeError, OSError):
        return None


def machine_info(*modules: str) -> dict:
    """CPU count, processor, Python and the versions of ``modules`` (those imported or importable)."""
    from importlib import metadata

    versions = {}
    for name in modules:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return {"cpu_count": os.cpu_count(), "machine": platform.processor() or platform.machine(),
            "platform": platform.platform(), "python": sys.version.split()[0], "versions": versions}
