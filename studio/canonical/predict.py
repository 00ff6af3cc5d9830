"""Run-time use of the CNN: one camera's mask + lights -> canonical shadows (what ``studio process`` calls).

The shipped weights live in ``studio/weights/`` and load with no network.

With ``fallback="inflated"``, a mask whose shape lies outside the training masks
(:meth:`studio.canonical.ood.MaskShapeModel.unusual`, the statistics shipped beside the weights) gets
baseline (b)'s shadows (:mod:`studio.canonical.baseline_inflate`) on the same canonical frame instead of
the CNN's: a method that needs no training does not fail the way a network does far from its data.
Measured (docs/cnn/README.md, "The fallback"): RobotExpressive, every view unusual, IoU 0.260 -> 0.531;
the MakeHuman test split (5 of 2,000 entries unusual) and CesiumMan and RiggedFigure (none) keep the
CNN's figures.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from calib.camera import Camera
from calib.errors import InputError
from calib.plane import Plane
from calib.virtual import DEFAULT_PAD, CanonicalFrame
from studio.canonical.baseline_inflate import inflated_shadow
from studio.canonical.canonicalize import canonical_mask
from studio.canonical.checkpoint import load_model
from studio.canonical.illumination import light_geometry, n_channels
from studio.canonical.inputs import forward, live_inputs
from studio.canonical.root_net import ROOTS, subject_from_mask
from studio.weights import SHADOW_CNN

DEFAULT_WEIGHTS = SHADOW_CNN
FALLBACKS = ("inflated", "none")  # what replaces the CNN on an unusual mask shape


@dataclass
class CanonicalPrediction:
    """The CNN's output for one frame.

    Attributes:
        frame: the canonical frame from this camera's g and h.
        canonical_mask: (N, N) float32 in [0, 1], the input mask on the segmentation plane.
        shadows: (K, N, N) float32 occupancy in [0, 1], one per light (canonical shadow planes).
        lights: (K, 3) float, world.
        theta: (K,) camera-light planar angles in degrees.
        fallback: None where the shadows are the CNN's; else why they are baseline (b)'s (the mask's
            shape is unusual).
    """

    frame: CanonicalFrame
    canonical_mask: np.ndarray
    shadows: np.ndarray
    lights: np.ndarray
    theta: np.ndarray
    fallback: str | None = None


def stored_root(blob: dict, path: Path) -> str:
    """How the checkpoint's training frames found g and h (``meta["root"]``: "estimated", "learned" or
    "true"; older checkpoints were trained on "estimated"); InputError for anything else."""
    meta = blob.get("meta", {})
    root = meta.get("root", "estimated") if isinstance(meta, dict) else None
    if root not in ROOTS:
        raise InputError(f"{path}: the checkpoint's meta root must be one of {', '.join(ROOTS)}, got {str(root)[:40]!r}")
    return root


def runtime_root(blob: dict, path: Path) -> str:
    """The root definition to canonicalise one mask on for this checkpoint: the one it was trained
    with, except that a model trained on true-root frames runs on the best one mask gives, the learned one."""
    root = stored_root(blob, path)
    return "learned" if root == "true" else root


def stored_pad(blob: dict, path: Path, default: float) -> float:
    """The checkpoint's ``meta["pad"]`` (texture side / height), or ``default``; InputError if it is not > 0."""
    meta = blob.get("meta", {})
    pad = meta.get("pad", default) if isinstance(meta, dict) else None
    ok = not isinstance(pad, bool) and isinstance(pad, (int, float)) and 0 < pad <= 1e6
    if not ok:
        raise InputError(f"{path}: the checkpoint's meta pad must be a positive number, got {str(pad)[:40]!r}")
    return float(pad)


class ShadowPredictor:
    """A loaded CNN; ``predict`` canonicalises a mask and predicts the shadow for each light.

    ``flip``: horizontal-flip test-time averaging (:func:`studio.canonical.inputs.forward`).
    ``fallback``: "inflated" gives an unusual mask baseline (b)'s shadows (module docstring); "none" always
    runs the CNN. Weights without shape statistics beside them (``<stem>.ood.json``) have no fallback.
    """

    def __init__(self, checkpoint=None, device: str = "cpu", pad: float = DEFAULT_PAD, flip: bool = False,
                 fallback: str = "none"):
        path = Path(checkpoint) if checkpoint else DEFAULT_WEIGHTS
        if not path.is_file():
            raise InputError(f"{path}: CNN weights not found" + (
                "" if checkpoint else " (the shipped model is missing; pass --checkpoint)"))
        self.model, self.cfg, blob = load_model(path, device=device)
        self.device, self.pad, self.path, self.flip = device, stored_pad(blob, path, pad), path, flip
        self.root = runtime_root(blob, path)
        if fallback not in FALLBACKS:
            raise InputError(f"fallback must be one of {', '.join(FALLBACKS)}, not {str(fallback)[:40]!r}")
        self.fallback = fallback
        self.shape = None
        if fallback == "inflated":
            from studio.canonical.ood import MaskShapeModel

            self.shape = MaskShapeModel.beside(path)
        wanted = 1 + n_channels(self.cfg.illumination) + self.cfg.prior
        if self.cfg.in_channels != wanted:
            raise InputError(f"{path}: the model reads {self.cfg.in_channels} input channels, but its "
                             f"illumination {self.cfg.illumination!r} and prior {self.cfg.prior} give {wanted}")

    @property
    def n(self) -> int:
        return self.cfg.n

    def predict(self, mask, camera: Camera, lights, floor: Plane | None = None, up=None,
                source: str = "mask", frame: CanonicalFrame | None = None) -> CanonicalPrediction:
        """(H, W) mask of ``camera`` and ``lights`` (K, 3) world -> canonical shadows.

        The canonical frame comes from the mask's own g and h, by the root definition the model was
        trained with (``self.root``, :func:`studio.canonical.root_net.subject_from_mask`), or is
        ``frame`` when given (e.g. a smoothed root track); its N and pad must be the model's.
        """
        floor = floor or Plane.floor()
        if frame is None:
            est = subject_from_mask(mask, camera, floor, up, source=source, root=self.root)
            frame = CanonicalFrame(est.g, est.h, n=self.n, pad=self.pad, up=floor.normal if up is None else up)
        elif (frame.n, frame.pad) != (self.n, self.pad):
            raise InputError(f"{source}: canonical frame has N {frame.n}, pad {frame.pad}; the model needs "
                             f"N {self.n}, pad {self.pad}")
        canon = canonical_mask(mask, camera, frame)
        lights = np.asarray(lights, float).reshape(-1, 3)
        geoms = [light_geometry(L, camera.center, frame.center, frame.up) for L in lights]
        theta = np.array([g.theta for g in geoms])
        reason = self.shape.unusual(canon) if self.shape is not None and len(lights) else None
        if reason is not None:
            y = np.stack([inflated_shadow(canon, camera.center, frame, L) for L in lights])
            return CanonicalPrediction(frame, canon, y, lights, theta, f"{reason}: baseline (b) used")
        priors = [self._prior(canon, camera, frame, L) for L in lights]
        x = np.stack([live_inputs(canon >= 0.5, g, self.n, self.cfg.illumination, p) for g, p in zip(geoms, priors)])
        return CanonicalPrediction(frame, canon, forward(self.model, x, self.device, self.flip), lights, theta)

    def _prior(self, canon, camera: Camera, frame: CanonicalFrame, light):
        """Baseline (b)'s shadow for models that read it (``cfg.prior``), else None."""
        if not self.cfg.prior:
            return None
        return inflated_shadow(canon, camera.center, frame, light)
