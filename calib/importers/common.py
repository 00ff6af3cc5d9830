"""Helpers shared by the importers: rotations read from text files, image sizes from images."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from calib.errors import CalibError

# Text formats print rotations with a few digits; re-orthonormalise within this, refuse beyond.
ROTATION_REPAIR_TOL = 1e-3


def nearest_rotation(R, where: str) -> np.ndarray:
    """(3, 3) float -> the nearest rotation (SVD), when ``R`` is one up to printing precision.

    Raises a one-line :class:`CalibError` naming ``where`` for a reflection or a matrix that
    is not a rotation at all.
    """
    R = np.asarray(R, dtype=float)
    if R.shape != (3, 3) or not np.all(np.isfinite(R)):
        raise CalibError(f"{where}: R must be a finite 3x3 matrix")
    if np.linalg.det(R) < 0:
        raise CalibError(f"{where}: R has det -1 (a reflection, not a rotation)")
    err = np.abs(R @ R.T - np.eye(3)).max()
    if err > ROTATION_REPAIR_TOL:
        raise CalibError(f"{where}: R is not orthonormal (max |R R^T - I| = {err:.2g})")
    u, _, vt = np.linalg.svd(R)
    return u @ vt


def image_size_of(path) -> tuple[int, int]:
    """(width, height) of an image file, reading only its header."""
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as im:
            return im.size
    except (OSError, UnidentifiedImageError) as e:
        raise CalibError(f"{path}: cannot read the image size ({e})") from None


def parse_image_size(value, where: str) -> tuple[int, int] | None:
    """None, (W, H), [W, H] or "WxH" -> (W, H) positive ints, or None."""
    if value is None:
        return None
    if isinstance(value, str):
        parts = value.lower().replace(",", "x").split("x")
    else:
        parts = list(value)
    try:
        w, h = (int(p) for p in parts)
    except (TypeError, ValueError):
        raise CalibError(f"{where}: image size must be W H (two integers), got {value!r}") from None
    if w <= 0 or h <= 0:
        raise CalibError(f"{where}: image size must be positive, got {w}x{h}")
    return w, h


def check_source(path, what: str) -> Path:
    """``path`` as a Path; a one-line error when it does not exist."""
    path = Path(path)
    if not path.exists():
        raise CalibError(f"{path}: no such {what}")
    return path
