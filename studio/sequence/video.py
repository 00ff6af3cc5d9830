"""A video file per camera (``masks.mp4``, ``images.mp4``): frame i of the video is frame index i.

Decoding is sequential: reading frame k after frame k-1 costs one decode; a jump
forward skips frames with ``grab``; a jump back reopens the file. Exact, with no
reliance on the container's seek accuracy. Frames stream: one decoder and one frame are
held, whatever the video's length. An unpickled copy (a Dask worker) opens its own decoder.
A *forked* child cannot: OpenCV's decoder hangs when opened in a child forked after the
parent used one (measured), so the local forking workers are not used for video masks
(:meth:`studio.sequence.loader.Sequence.forks_safely`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from calib.errors import InputError
from studio.sequence.imagefile import size_mismatch

VIDEO_SUFFIXES = (".mp4", ".mov", ".mkv", ".avi")


class VideoFrames:
    """Frames of one video file, decoded lazily with OpenCV.

    Attributes:
        path: the video file.
        n_frames: frame count from the container header.
        size: (width, height) in pixels.
        fps: the container's frame rate, or None if it gives none.
    """

    kind = "video"

    def __init__(self, path: Path):
        import cv2

        self.path = Path(path)
        cap = self._open()
        self.n_frames = int(round(cap.get(cv2.CAP_PROP_FRAME_COUNT)))
        self.size = (int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT)))
        fps = cap.get(cv2.CAP_PROP_FPS)
        self.fps = float(fps) if fps and np.isfinite(fps) and fps > 0 else None
        cap.release()
        if self.n_frames <= 0 or min(self.size) <= 0:
            raise InputError(f"{self.path}: corrupt or unreadable video (no frames)")
        self.kind = self.path.suffix.lower().lstrip(".")
        self._cap = None
        self._next = 0

    def __getstate__(self) -> dict:
        return {**self.__dict__, "_cap": None, "_next": 0}

    def _open(self):
        import cv2

        if not self.path.is_file():
            raise InputError(f"{self.path}: no such video file")
        cap = cv2.VideoCapture(str(self.path))
        if not cap.isOpened():
            raise InputError(f"{self.path}: corrupt or unreadable video")
        return cap

    @property
    def frames(self) -> list[int]:
        return list(range(self.n_frames))

    def where(self, frame: int) -> str:
        return f"{self.path} frame {frame}"

    def check_size(self, expected: tuple[int, int], camera: str, calib_path) -> None:
        if tuple(self.size) != tuple(expected):
            raise size_mismatch(self.path, self.size, camera, expected, calib_path)

    def read(self, frame: int, color: bool) -> np.ndarray:
        """Decode one frame: (H, W, 3) uint8, RGB if ``color`` else BGR as decoded."""
        if not 0 <= frame < self.n_frames:
            raise InputError(f"{self.path}: no frame {frame} (the video has {self.n_frames})")
        if self._cap is None or frame < self._next:
            self.close()
            self._cap, self._next = self._open(), 0
        while self._next < frame:
            self._grab_or_fail(self._cap.grab())
        ok, img = self._cap.read()
        self._grab_or_fail(ok)
        return np.ascontiguousarray(img[:, :, ::-1]) if color else img

    def _grab_or_fail(self, ok: bool) -> None:
        if not ok:
            frame, self._next = self._next, self.n_frames + 1
            raise InputError(f"{self.path}: cannot decode frame {frame} (the header says "
                             f"{self.n_frames} frames; the file may be truncated or corrupt)")
        self._next += 1

    def close(self) -> None:
        if self._cap is not None:
            self._cap.release()
            self._cap = None
