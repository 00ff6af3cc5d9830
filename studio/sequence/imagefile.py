"""Frame files on disk: their size from the header alone (no decoding), and decoding them.

Header reads cost one small file read, so a sequence of thousands of frames is
checked at open time in a fraction of a second; pixels are decoded only on load.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

from calib.errors import InputError

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_JPEG_SOF = {0xC0, 0xC1, 0xC2, 0xC3, 0xC5, 0xC6, 0xC7, 0xC9, 0xCA, 0xCB, 0xCD, 0xCE, 0xCF}
_JPEG_STANDALONE = {0x01, *range(0xD0, 0xDA)}


def header_size(path: Path) -> tuple[int, int]:
    """(width, height) of a PNG or JPEG from its header; a one-line InputError if it is corrupt."""
    try:
        with open(path, "rb") as f:
            size = _png_size(f) if path.suffix.lower() == ".png" else _jpeg_size(f)
    except OSError as e:
        raise InputError(f"{path}: cannot read the file ({e.strerror})") from None
    if size is None or min(size) <= 0:
        kind = "PNG" if path.suffix.lower() == ".png" else "JPEG"
        raise InputError(f"{path}: corrupt or not a {kind} file (unreadable header)")
    return size


def _png_size(f) -> tuple[int, int] | None:
    head = f.read(24)
    if len(head) < 24 or head[:8] != PNG_SIGNATURE or head[12:16] != b"IHDR":
        return None
    return struct.unpack(">II", head[16:24])


def _jpeg_size(f) -> tuple[int, int] | None:
    """Walk the JPEG markers up to the first start-of-frame segment."""
    if f.read(2) != b"\xff\xd8":
        return None
    while True:
        byte = f.read(1)
        if byte != b"\xff":
            return None
        while byte == b"\xff":  # fill bytes before the marker code
            byte = f.read(1)
        if not byte:
            return None
        marker = byte[0]
        if marker in _JPEG_STANDALONE:
            continue
        raw = f.read(2)
        if len(raw) < 2:
            return None
        length = struct.unpack(">H", raw)[0]
        if marker in _JPEG_SOF:
            seg = f.read(5)
            if len(seg) < 5:
                return None
            height, width = struct.unpack(">HH", seg[1:5])
            return width, height
        f.seek(length - 2, 1)


def read_image(path: Path, flags: int) -> np.ndarray:
    """Decode ``path`` with ``cv2.imread(path, flags)``; a one-line InputError if it fails."""
    import cv2

    img = cv2.imread(str(path), flags)
    if img is None:
        raise InputError(f"{path}: corrupt or unreadable image")
    return img


def size_mismatch(where, size, camera: str, expected, calib_path) -> InputError:
    """The one error for a frame whose (W, H) differs from the camera's calibrated image_size."""
    return InputError(f"{where}: frame is {size[0]}x{size[1]} but camera {camera!r} is "
                      f"{expected[0]}x{expected[1]} in {calib_path}: "
                      "calib.json image_size does not match the frames")
