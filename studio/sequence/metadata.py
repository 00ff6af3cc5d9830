"""``sequence.json``: optional metadata of a sequence folder.

``{"fps": 30, "n_frames": F, "cameras": [...], "character": ..., "motion": ..., "seed": ...}``;
every key is optional and unknown keys are kept as they are.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from calib.errors import InputError

FILENAME = "sequence.json"


def read_json(path: Path) -> dict:
    """A JSON object from ``path``; one-line InputError if it is unreadable or not an object."""
    try:
        data = json.loads(path.read_text(), parse_constant=lambda c: math.nan)
    except OSError as e:
        raise InputError(f"{path}: cannot read the file ({e.strerror})") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise InputError(f"{path}: not valid JSON ({e})") from None
    except RecursionError:
        raise InputError(f"{path}: not valid JSON (nested too deeply)") from None
    if not isinstance(data, dict):
        raise InputError(f"{path}: expected a JSON object")
    return data


def read_metadata(seq_dir: Path) -> dict:
    """The checked contents of ``seq_dir/sequence.json``, or {} when there is none."""
    path = seq_dir / FILENAME
    if not path.exists():
        return {}
    meta = read_json(path)
    fps = meta.get("fps")
    if fps is not None and not _positive_number(fps):
        raise InputError(f"{path}: 'fps' must be a positive number, got {str(fps)[:20]!r}")
    n = meta.get("n_frames")
    if n is not None and (isinstance(n, bool) or not isinstance(n, int) or n <= 0):
        raise InputError(f"{path}: 'n_frames' must be a positive integer, got {n!r}")
    cams = meta.get("cameras")
    if cams is not None and (not isinstance(cams, list) or not all(isinstance(c, str) for c in cams)):
        raise InputError(f"{path}: 'cameras' must be a list of camera names")
    return meta


def _positive_number(value) -> bool:
    """True for a finite JSON number > 0 (not true/false, not a quoted number, not an int past float's range)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    try:
        return math.isfinite(float(value)) and value > 0
    except OverflowError:
        return False
