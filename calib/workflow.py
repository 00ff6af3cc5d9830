"""Whole calibration tasks, file to file: save an imported rig, calibrate from ChArUco images,
write a printable board, summarise a rig.

The ``studio calib`` commands are thin adapters over these. calib sits below ``studio.console``
(docs/design.md, "Layering"), so messages go through the ``info`` and ``warn`` callables given.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from calib.charuco import BoardSpec, calibrate_charuco_folder
from calib.charuco_synth import board_texture
from calib.errors import InputError
from calib.fileio import check_writable, write_image_atomic
from calib.io import Rig, save_calib

RIG_COLUMNS = ("camera", "size", "fx", "fy", "cx", "cy", "distortion", "centre (m)", "hfov")


def save_rig(rig: Rig, out: Path, force: bool, source, info=print) -> None:
    """Write ``rig`` to ``out`` (calib.json), refusing an existing file unless ``force``."""
    check_writable(out, force)
    save_calib(rig, out, force=True)
    info(f"wrote {out}: {len(rig)} cameras from {source}")


def _board_spec(squares, square: float, marker: float, dictionary: str) -> BoardSpec:
    return BoardSpec(tuple(squares), square, marker, dictionary)


def calibrate_charuco_to(images_dir: Path, out: Path, squares=(7, 5), square: float = 0.04, marker: float = 0.03,
                         dictionary: str = "DICT_4X4_50", reference: str = "", board_on_floor: bool = False,
                         k3: bool = False, tangential: bool = False, force: bool = False, progress=None,
                         info=print, warn=print):
    """Calibrate from ``images_dir/<camera>/<instant>.png`` and write calib.json to ``out``; returns the result."""
    check_writable(out, force)
    if len(squares) != 2:
        raise InputError(f"--squares takes two numbers (columns rows), got {squares}")
    spec = _board_spec(squares, square, marker, dictionary)
    result = calibrate_charuco_folder(images_dir, spec, reference=reference or None, fix_k3=not k3,
                                      tangential=tangential, board_on_floor=board_on_floor, progress=progress)
    for name, cal in result.cameras.items():
        skipped = result.skipped.get(name, [])
        info(f"{name}: {len(cal.detections)} board views, intrinsic RMS {cal.rms:.3f} px"
             + (f", board not found in {len(skipped)} ({', '.join(skipped[:5])})" if skipped else ""))
    info(f"world = the board at instant {result.reference!r}; joint RMS {result.rms:.3f} px")
    if result.rms > 1.0:
        warn(f"reprojection RMS {result.rms:.2f} px is high: check the board size and the image pairing")
    save_rig(result.rig, out, True, images_dir, info)
    return result


def write_board(out: Path, squares=(7, 5), square: float = 0.04, marker: float = 0.03,
                dictionary: str = "DICT_4X4_50", dpi: int = 300, force: bool = False, info=print) -> np.ndarray:
    """Write a printable board image (PNG) to ``out``; returns the gray image."""
    check_writable(out, force)
    if len(squares) != 2 or dpi <= 0:
        raise InputError("--squares takes two numbers (columns rows) and --dpi must be positive")
    spec = _board_spec(squares, square, marker, dictionary)
    img = board_texture(spec, px_per_m=dpi / 0.0254, margin_m=0.01)
    write_image_atomic(out, np.repeat(img[:, :, None], 3, axis=2), force=True)
    w, h = spec.size_m
    info(f"wrote {out}: {img.shape[1]}x{img.shape[0]} px; print at {dpi} dpi so the squares "
         f"measure {square * 1000:g} mm (board {w * 1000:g} x {h * 1000:g} mm)")
    return img


def rig_rows(rig: Rig) -> list[tuple[str, ...]]:
    """One row of text cells per camera, in the order of :data:`RIG_COLUMNS`."""
    rows = []
    for cam in rig.cameras.values():
        K, c = cam.K, cam.center
        hfov = math.degrees(2 * math.atan(cam.width / (2 * K[0, 0])))
        rows.append((cam.name, f"{cam.width}x{cam.height}", f"{K[0, 0]:.1f}", f"{K[1, 1]:.1f}",
                     f"{K[0, 2]:.1f}", f"{K[1, 2]:.1f}", "yes" if cam.has_distortion else "no",
                     f"({c[0]:.3f}, {c[1]:.3f}, {c[2]:.3f})", f"{hfov:.1f}"))
    return rows


def floor_text(rig: Rig) -> str:
    """The rig's floor in words: "unknown", or its normal and offset."""
    if rig.floor is None:
        return "floor: unknown"
    return f"floor: normal {rig.floor.normal.round(4).tolist()}, offset {rig.floor.offset:.4f}"
