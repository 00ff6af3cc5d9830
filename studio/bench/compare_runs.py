"""Whether two ``studio process`` output folders hold the same results, apart from the clock.

Every file is compared byte for byte, except where a run's own timing is part of it:

- JSON files are compared as values without their timing keys (:data:`TIMING_KEYS`, and any
  key ending in ``_ms``) and the run's own facts (command, pid, start and end times);
- ``scores.csv`` without its ``*_ms`` columns;
- files drawn from timings (``report.html``, ``charts/speed_accuracy.png``) and the per-frame
  records under ``cache/`` (which hold the frames' timings) are left out.

Videos, images, meshes and every score must be identical.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

TIMING_KEYS = {"timings", "timings_s", "ms", "seconds", "update_seconds", "build_seconds", "mean_render_seconds",
               "stage_times", "command", "pid", "started", "finished"}
TIMED_FILES = {"report.html", "charts/speed_accuracy.png"}


def _untimed(value):
    if isinstance(value, dict):
        return {k: _untimed(v) for k, v in value.items() if k not in TIMING_KEYS and not k.endswith("_ms")}
    if isinstance(value, list):
        return [_untimed(v) for v in value]
    return value


def _csv_untimed(data: bytes) -> list[dict]:
    rows = list(csv.DictReader(io.StringIO(data.decode())))
    return [{k: v for k, v in r.items() if not k.endswith("_ms")} for r in rows]


def _compared(rel: str) -> bool:
    return rel not in TIMED_FILES and not rel.startswith("cache/")


def differences(a, b) -> list[str]:
    """The files (relative paths) in which output folders ``a`` and ``b`` differ (module docstring),
    including files found in only one of them; [] when they hold the same results."""
    a, b = Path(a), Path(b)
    files_a = {str(p.relative_to(a)) for p in a.rglob("*") if p.is_file()}
    files_b = {str(p.relative_to(b)) for p in b.rglob("*") if p.is_file()}
    out = sorted(f"{r} (only in {a if r in files_a else b})" for r in files_a ^ files_b if _compared(r))
    for rel in sorted(files_a & files_b):
        if not _compared(rel):
            continue
        x, y = (a / rel).read_bytes(), (b / rel).read_bytes()
        if x == y:
            continue
        if rel.endswith(".json") and _untimed(json.loads(x)) == _untimed(json.loads(y)):
            continue
        if rel.endswith(".csv") and _csv_untimed(x) == _csv_untimed(y):
            continue
        out.append(rel)
    return out
