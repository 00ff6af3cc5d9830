"""BVH motion capture files: parse the hierarchy and motion, evaluate global joint rotations.

The BVH frame is the file's own (Y up for every shipped clip); rotations are
evaluated with the channel order read from each joint's CHANNELS line (BVH
convention: the listed Euler rotations compose left to right, ``R = R1 @ R2 @ R3``,
each about the parent-aligned axis). End Sites become joints named
``<parent>_end`` with no channels, so every bone has a tail.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from calib.errors import InputError

_AXES = {"X": 0, "Y": 1, "Z": 2}


@dataclass(frozen=True)
class Bvh:
    """A parsed BVH file.

    Attributes:
        path: the file it came from (for messages).
        names: joint names, parents before children; End Sites are ``<parent>_end``.
        parents: ``(J,) int`` parent index per joint, -1 for the root.
        offsets: ``(J, 3) float`` rest offset from the parent, file units, BVH frame.
        channels: per joint, its channel names (e.g. ``("Zrotation", "Yrotation", "Xrotation")``).
        motion: ``(F, C) float`` the MOTION block, one row per frame (degrees, file units).
        frame_time: seconds per frame.
    """

    path: str
    names: tuple[str, ...]
    parents: np.ndarray
    offsets: np.ndarray
    channels: tuple[tuple[str, ...], ...]
    motion: np.ndarray
    frame_time: float

    @property
    def n_frames(self) -> int:
        return int(self.motion.shape[0])

    @property
    def fps(self) -> float:
        return 1.0 / self.frame_time

    def index(self, name: str) -> int:
        return self.names.index(name)

    def rest_positions(self) -> np.ndarray:
        """``(J, 3) float`` joint positions in the rest pose (all channels zero), file units."""
        pos = np.zeros_like(self.offsets)
        for j, p in enumerate(self.parents):
            pos[j] = self.offsets[j] + (pos[p] if p >= 0 else 0.0)
        return pos

    def rest_height(self) -> float:
        """Vertical (Y) extent of the rest skeleton, file units."""
        y = self.rest_positions()[:, 1]
        return float(y.max() - y.min())

    def hip_height(self) -> float:
        """Height of the root joint above the lowest rest joint, file units (leg length)."""
        y = self.rest_positions()[:, 1]
        return float(y[0] - y.min())

    def local_rotations(self) -> np.ndarray:
        """``(F, J, 3, 3) float`` each joint's rotation relative to its parent, per frame."""
        from scipy.spatial.transform import Rotation

        n_f, n_j = self.n_frames, len(self.names)
        rot = np.broadcast_to(np.eye(3), (n_f, n_j, 3, 3)).copy()
        col = 0
        for j, chans in enumerate(self.channels):
            axes = "".join(c[0] for c in chans if c.endswith("rotation"))
            cols = [col + k for k, c in enumerate(chans) if c.endswith("rotation")]
            if axes:
                # Intrinsic rotations in the listed order = R1 @ R2 @ R3 (upper-case in scipy).
                rot[:, j] = Rotation.from_euler(axes.upper(), self.motion[:, cols],
                                                degrees=True).as_matrix()
            col += len(chans)
        return rot

    def global_rotations(self) -> np.ndarray:
        """``(F, J, 3, 3) float`` each joint's rotation from its rest orientation, BVH frame.

        The BVH rest pose has every rotation zero, so this is the product of the local
        rotations from the root down.
        """
        local = self.local_rotations()
        glob = np.empty_like(local)
        for j, p in enumerate(self.parents):
            glob[:, j] = local[:, j] if p < 0 else glob[:, p] @ local[:, j]
        return glob

    def root_translation(self) -> np.ndarray:
        """``(F, 3) float`` the root's position channels per frame (file units, BVH frame)."""
        chans = self.channels[0]
        out = np.zeros((self.n_frames, 3))
        for k, c in enumerate(chans):
            if c.endswith("position"):
                out[:, _AXES[c[0]]] = self.motion[:, k]
        return out + self.offsets[0]


def read_bvh(path: str | Path) -> Bvh:
    """Parse a BVH file; raise :class:`InputError` naming the file on malformed input."""
    path = Path(path)
    try:
        tokens = path.read_text(errors="replace").split()
    except OSError as exc:
        raise InputError(f"{path}: cannot read BVH file ({exc.strerror})") from None
    try:
        return _parse(str(path), tokens)
    except (ValueError, IndexError) as exc:
        raise InputError(f"{path}: not a valid BVH file ({exc})") from None


def _parse(path: str, tok: list[str]) -> Bvh:
    if not tok or tok[0] != "HIERARCHY":
        raise ValueError("missing HIERARCHY")
    names, parents, offsets, channels = [], [], [], []
    stack: list[int] = []
    i = 1
    while tok[i] != "MOTION":
        t = tok[i]
        if t in ("ROOT", "JOINT", "End"):
            name = tok[i + 1] if t != "End" else names[stack[-1]] + "_end"
            names.append(name)
            parents.append(stack[-1] if stack else -1)
            channels.append(())
            offsets.append([0.0, 0.0, 0.0])
            i += 2
        elif t == "{":
            stack.append(len(names) - 1)
            i += 1
        elif t == "}":
            stack.pop()
            i += 1
        elif t == "OFFSET":
            offsets[-1] = [float(v) for v in tok[i + 1:i + 4]]
            i += 4
        elif t == "CHANNELS":
            n = int(tok[i + 1])
            channels[-1] = tuple(tok[i + 2:i + 2 + n])
            i += 2 + n
        else:
            raise ValueError(f"unexpected token {t!r} in HIERARCHY")
    if tok[i + 1] != "Frames:" or tok[i + 3:i + 5] != ["Frame", "Time:"]:
        raise ValueError("MOTION block lacks 'Frames:' / 'Frame Time:'")
    n_frames, frame_time = int(tok[i + 2]), float(tok[i + 5])
    n_ch = sum(len(c) for c in channels)
    values = np.asarray(tok[i + 6:i + 6 + n_frames * n_ch], dtype=float)
    if values.size != n_frames * n_ch or frame_time <= 0:
        raise ValueError(f"expected {n_frames} frames of {n_ch} channels, got {values.size} values")
    return Bvh(path, tuple(names), np.asarray(parents, dtype=int), np.asarray(offsets, float),
               tuple(channels), values.reshape(n_frames, n_ch), frame_time)
