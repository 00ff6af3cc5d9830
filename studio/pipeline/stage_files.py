"""Reading earlier stages' outputs back, for commands whose *input* they are (``studio render sequence``).

``studio process`` never uses these: its stages hand records over in memory. The files are
in the calibration's frame and unit; each reader maps them into the scene's internal world.

- a hull folder: ``000000.ply`` ... (``studio recon``'s ``meshes/``), or ``truth``;
- a canonical folder: ``<light>/000000.png`` (or ``000000.png`` with one light) and
  ``frames.json`` (:mod:`studio.pipeline.cnn_stage`), or ``truth``: the true meshes'
  canonical shadows on the true g and h.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from calib.errors import InputError
from calib.virtual import DEFAULT_PAD, CanonicalFrame
from recon.mesh import read_ply
from recon.shadow import canonical_shadow
from studio.pipeline.scene import Scene


def read_hull(spec: str, scene: Scene, f: int) -> tuple[np.ndarray, np.ndarray]:
    """((V, 3) float, internal world; (F, 3) int): frame ``f``'s hull from a PLY folder, or the truth."""
    if spec == "truth":
        if scene.seq.truth is None:
            raise InputError(f"{scene.seq.root}: '--hull truth' needs a truth/ folder")
        return scene.seq.truth.mesh(f)
    path = Path(spec) / f"{f:06d}.ply"
    if not path.is_file():
        raise InputError(f"{path}: no hull mesh for frame {f}")
    mesh = read_ply(path)
    return scene.to_world.points(mesh.vertices), mesh.faces


class CanonicalFolder:
    """Canonical shadows per frame and light from a folder (module doc) or from the truth."""

    def __init__(self, spec: str, scene: Scene, n: int):
        self.truth, self.scene, self.n = spec == "truth", scene, n
        self.root = None if self.truth else Path(spec)
        self.frames: dict[int, CanonicalFrame] = {}
        if self.truth:
            if scene.seq.truth is None:
                raise InputError(f"{scene.seq.root}: 'truth' canonical shadows need a truth/ folder")
        elif not self.root.is_dir():
            raise InputError(f"{self.root}: no such canonical shadow folder")
        elif (self.root / "frames.json").is_file():
            self.frames = _read_frames(self.root / "frames.json", scene)

    def frame(self, f: int) -> CanonicalFrame:
        """Frame ``f``'s canonical frame, internal world: frames.json's, else the truth's g and h."""
        if f in self.frames:
            return self.frames[f]
        truth = self.scene.seq.truth
        if truth is None:
            raise InputError(f"{self.root}: no canonical frame for frame {f} (no frames.json entry, no truth/)")
        return CanonicalFrame(truth.g(f), truth.h(f), n=self.n, pad=DEFAULT_PAD, up=self.scene.up)

    def textures(self, f: int) -> dict[str, np.ndarray]:
        """light name -> (N, N) uint8 canonical shadow (255 = occluder) of frame ``f``."""
        if self.truth:
            v, faces = self.scene.seq.truth.mesh(f)
            frame = self.frame(f)
            return {s.name: canonical_shadow(v, faces, frame, s.L).astype(np.uint8) * 255 for s in self.scene.lights}
        return {s.name: self._read(f, s.name) for s in self.scene.lights}

    def _read(self, f: int, light: str) -> np.ndarray:
        import cv2

        path = self.root / light / f"{f:06d}.png"
        if not path.is_file() and len(self.scene.lights) == 1:
            path = self.root / f"{f:06d}.png"
        img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        if img is None:
            raise InputError(f"{path}: missing or unreadable canonical shadow (light {light!r}, frame {f})")
        if img.shape[0] != img.shape[1]:
            raise InputError(f"{path}: a canonical shadow must be square, got {img.shape[1]}x{img.shape[0]}")
        return img


def _read_frames(path: Path, scene: Scene) -> dict[int, CanonicalFrame]:
    """frames.json -> frame -> CanonicalFrame, internal world (its frames are in the calibration's frame)."""
    try:
        data = json.loads(path.read_text())
        entries = data["frames"]
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise InputError(f"{path}: not a canonical frames file ({e!r})") from None
    out = {}
    for i, e in enumerate(entries):
        if not isinstance(e, dict) or "canonical" not in e:
            raise InputError(f"{path}: frames[{i}] has no 'canonical' frame (written by an older studio? rerun it)")
        c = CanonicalFrame.from_dict(e["canonical"], f"{path}: frames[{i}]")
        out[int(e["frame"])] = c.mapped(scene.to_world)
    return out
