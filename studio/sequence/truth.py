"""``truth/``: the known truth of a synthetic sequence (posed meshes, floor contact point, height).

::

    truth/meshes/000000.ply ...   # posed true mesh per frame, world frame (metres, Z up)
    truth/subject.json            # {"frames": [{"frame": 0, "g": [x, y, z], "h": 1.74}, ...],
                                  #  "character": ..., "motion": ...}
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from calib.errors import InputError
from recon.mesh import read_ply
from studio.sequence.metadata import read_json

FOLDER = "truth"


class Truth:
    """Per-frame truth of a synthetic sequence.

    Lengths and points are in the calibration's own frame, or, with ``to_world``, mapped
    by that :class:`calib.similarity.Similarity` (see :meth:`aligned`).

    Attributes:
        folder: the ``truth/`` folder.
        frames: the frame indices that subject.json describes, sorted.
        character, motion: as subject.json names them (None if absent).
    """

    def __init__(self, folder: Path, to_world=None):
        self.folder = Path(folder)
        self.to_world = to_world
        path = self.folder / "subject.json"
        if not path.is_file():
            raise InputError(f"{path}: missing (a truth/ folder needs subject.json)")
        data = read_json(path)
        self._subject = _parse_frames(data.get("frames"), path)
        self.frames = sorted(self._subject)
        self.character = data.get("character")
        self.motion = data.get("motion")

    def aligned(self, to_world) -> "Truth":
        """The same truth with every point and length mapped by ``to_world`` (a Similarity)."""
        out = object.__new__(Truth)
        out.__dict__.update(self.__dict__)
        out.to_world = to_world
        return out

    def _entry(self, frame: int) -> tuple[np.ndarray, float]:
        try:
            return self._subject[frame]
        except KeyError:
            raise InputError(f"{self.folder / 'subject.json'}: no entry for frame {frame}") from None

    def g(self, frame: int) -> np.ndarray:
        """(3,) float, world: the subject's floor contact point in ``frame``."""
        g = self._entry(frame)[0].copy()
        return g if self.to_world is None else self.to_world.points(g)

    def h(self, frame: int) -> float:
        """The subject's height in ``frame`` (metres)."""
        h = self._entry(frame)[1]
        return h if self.to_world is None else self.to_world.length(h)

    def mesh_path(self, frame: int) -> Path:
        return self.folder / "meshes" / f"{frame:06d}.ply"

    def has_mesh(self, frame: int) -> bool:
        return self.mesh_path(frame).is_file()

    def mesh(self, frame: int) -> tuple[np.ndarray, np.ndarray]:
        """The posed true mesh of ``frame``: (V, 3) float vertices, world; (F, 3) int faces."""
        path = self.mesh_path(frame)
        if not path.is_file():
            raise InputError(f"{path}: no true mesh for frame {frame}")
        mesh = read_ply(path)
        v = mesh.vertices
        return (v if self.to_world is None else self.to_world.points(v)), mesh.faces

    def __repr__(self) -> str:
        return f"Truth({self.folder}, {len(self.frames)} frames, {self.character!r}, {self.motion!r})"


def _parse_frames(frames, path: Path) -> dict[int, tuple[np.ndarray, float]]:
    if not isinstance(frames, list) or not frames:
        raise InputError(f"{path}: 'frames' must be a non-empty list")
    out: dict[int, tuple[np.ndarray, float]] = {}
    for i, entry in enumerate(frames):
        try:
            frame, g, h = int(entry["frame"]), np.asarray(entry["g"], float), float(entry["h"])
        except (KeyError, TypeError, ValueError, OverflowError):
            raise InputError(f"{path}: frames[{i}] needs 'frame', 'g' [x, y, z] and 'h'") from None
        if g.shape != (3,) or not np.all(np.isfinite(g)) or not math.isfinite(h) or h <= 0:
            raise InputError(f"{path}: frames[{i}] (frame {frame}) needs a finite g [x, y, z] and h > 0")
        g.setflags(write=False)
        out[frame] = (g, h)
    return out
