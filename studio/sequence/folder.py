"""A folder of per-frame image files (``000000.png`` ...): the frame-file source of a camera."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from calib.errors import InputError
from studio.sequence.imagefile import header_size, read_image, size_mismatch

FRAME_NAME = re.compile(r"^(\d{6})\.(png|jpg|jpeg)$", re.IGNORECASE)


class FrameFolder:
    """Frames stored one file per frame, named by 6-digit frame index.

    Attributes:
        path: the folder.
        files: frame index -> file, sorted by frame.
        fps: always None (a folder has no frame rate).
    """

    fps = None

    def __init__(self, path: Path, suffixes: tuple[str, ...]):
        self.path = Path(path)
        self.files = _list_frames(self.path, suffixes)

    @property
    def frames(self) -> list[int]:
        return list(self.files)

    @property
    def kind(self) -> str:
        kinds = sorted({p.suffix.lower().lstrip(".").replace("jpeg", "jpg") for p in self.files.values()})
        return "+".join(kinds)

    def where(self, frame: int) -> Path:
        return self.files[frame]

    def check_size(self, expected: tuple[int, int], camera: str, calib_path) -> None:
        """Header-only check that every file is readable and ``expected`` (W, H) in size."""
        for path in self.files.values():
            size = header_size(path)
            if tuple(size) != tuple(expected):
                raise size_mismatch(path, size, camera, expected, calib_path)

    def read(self, frame: int, color: bool) -> np.ndarray:
        """Decode one frame: (H, W, 3) uint8 RGB if ``color``, else the stored array as is."""
        import cv2

        path = self.files[frame]
        if color:
            return np.ascontiguousarray(read_image(path, cv2.IMREAD_COLOR)[:, :, ::-1])
        return read_image(path, cv2.IMREAD_UNCHANGED)


def _list_frames(folder: Path, suffixes: tuple[str, ...]) -> dict[int, Path]:
    files: dict[int, Path] = {}
    for path in folder.iterdir():
        m = FRAME_NAME.match(path.name)
        if not m or path.suffix.lower() not in suffixes or not path.is_file():
            continue
        frame = int(m.group(1))
        if frame in files:
            raise InputError(f"{folder}: two files for frame {frame:06d} ({files[frame].name}, {path.name})")
        files[frame] = path
    if not files:
        names = " or ".join(f"000000{s}" for s in suffixes)
        raise InputError(f"{folder}: no frame files (expected files named like {names})")
    return dict(sorted(files.items()))
