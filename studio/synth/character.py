"""The interface every animated character offers to the sequence and dataset writers.

A character is a fixed triangle mesh (the drawn surface) whose vertices move per
frame. World frame and units follow docs/design.md (metres, Z up); the body stands on
z = 0 at its rest pose.
"""
from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Character(Protocol):
    """An animated, skinned mesh sampled at integer frames.

    Attributes:
        name: e.g. ``"makehuman:mh03"`` or ``"CesiumMan"``.
        motion: the motion clip's name, e.g. ``"cmu_35_01_walk"``.
        faces: ``(F, 3) int64`` triangles (quads split) of the drawn surface only.
        fps: frames per second of the motion.
        n_frames: number of frames; valid frames are ``0 .. n_frames - 1``.
    """

    name: str
    motion: str
    faces: np.ndarray
    fps: float
    n_frames: int

    def vertices(self, frame: int) -> np.ndarray:
        """``(V, 3) float`` world-frame vertex positions (metres, Z up) at ``frame``."""
        ...
