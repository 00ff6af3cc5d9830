"""The learned root: a small CNN that corrects the one-view floor contact point g (issue 16, item 2).

:func:`studio.canonical.canonicalize.estimate_subject` takes g from the lowest mask pixels. That
is the foot nearest the camera, at its nearest edge: on the MakeHuman test split g lands
21 cm from the truth (the footprint of the planted foot, :mod:`recon.subject`), 11 cm nearer the
camera on average and 13 cm off sideways when the nearer foot is the swinging one. Which foot
carries the weight, and how far its footprint reaches behind the visible edge, shows in the shape
of the legs, not in any one pixel.

:class:`RootNet` reads the canonical mask on the estimated frame (N = 128, pad 1.3, averaged
down to 64 x 64 by default, ``RootNetConfig.pool``) and two numbers: the camera's elevation above the frame's centre O (radians)
and its distance from O in units of 5 h. It predicts the true g as an offset from the estimate,
in units of h, along two horizontal axes of that frame:

- ``lateral``: ``depth x up``, the canonical camera's image right (a mask mirrored left to right
  mirrors this offset);
- ``depth``: the horizontal direction from the camera to the estimated g.

The offset used is the mean of the net's answers for the mask and for its mirror image
(:func:`predict_offsets`).

:func:`refine_subject` applies it. It keeps the geometric estimate where the mask's shape lies
outside the training masks (:class:`studio.canonical.ood.MaskShapeModel`), because a correction
learned on human bodies does not carry over to, for example, RobotExpressive, whose hands hang
below its feet (measured: 36 cm there without the net, 39 cm with it), and where the offset would
move g by more than half the height. Then h is measured again on the vertical through the new g.

The shipped weights are ``studio/weights/root_net_128.pt`` (``studio train-root``; docs/cnn/README.md
has the command and the measurements).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from calib.camera import Camera
from calib.errors import InputError
from calib.plane import Plane
from calib.virtual import CanonicalFrame
from studio.canonical.canonicalize import SubjectEstimate, canonical_mask, estimate_subject, height_on_vertical
from studio.canonical.checkpoint import load_weights, save_weights
from studio.weights import ROOT_NET

FORMAT = "studio-root-net"
FORMAT_VERSION = 1
ROOT_N, ROOT_PAD = 128, 1.3  # the canonical frame the net reads (the shipped datasets' N and pad)
POOL = 2                     # the default of RootNetConfig.pool: ROOT_N / pool = the net's input side
MAX_SHIFT = 0.5              # a correction that would move g by more than this many h is not applied
WEIGHTS = ROOT_NET
ROOTS = ("estimated", "learned", "true")  # how a canonical frame's g and h were found


@dataclass(frozen=True)
class RootNetConfig:
    """The architecture (stored in the checkpoint): the canonical mask averaged over ``pool`` x ``pool``
    texels, ``channels`` in the first of four stride-2 stages (doubling to 4x; one stage more at
    ``pool`` 1), a ``hidden``-unit layer, two outputs."""

    channels: int = 16
    hidden: int = 128
    pool: int = POOL

    def __post_init__(self):
        for name in ("channels", "hidden"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= 1024:
                raise ValueError(f"{name} must be an integer in 1..1024, got {v!r}"[:100])
        if self.pool not in (1, 2, 4) or isinstance(self.pool, bool):
            raise ValueError(f"pool must be 1, 2 or 4, got {self.pool!r}"[:100])

    @property
    def side(self) -> int:
        """The side of the net's input mask."""
        return ROOT_N // self.pool


def build_root_net(cfg: RootNetConfig):
    """A torch module: ((B, 1, S, S) mask, S = ``cfg.side``; (B, 2) scalars) -> (B, 2) offsets (lateral, depth) / h."""
    import torch
    from torch import nn

    class RootNet(nn.Module):
        def __init__(self):
            super().__init__()
            layers, cin = [], 1
            widths = (cfg.channels, 2 * cfg.channels, 4 * cfg.channels, 4 * cfg.channels)
            for co in widths + (4 * cfg.channels,) * (cfg.side // 64 - 1):  # down to 4 x 4
                layers += [nn.Conv2d(cin, co, 3, stride=2, padding=1), nn.ReLU(),
                           nn.Conv2d(co, co, 3, padding=1), nn.ReLU()]
                cin = co
            self.conv = nn.Sequential(*layers)
            side = min(cfg.side, 64) // 16
            self.fc = nn.Sequential(nn.Linear(cin * side * side + 2, cfg.hidden), nn.ReLU(), nn.Linear(cfg.hidden, 2))

        def forward(self, x, scalars):
            return self.fc(torch.cat([self.conv(x).flatten(1), scalars], 1))

    return RootNet()


def root_axes(g, eye, up) -> tuple[np.ndarray, np.ndarray]:
    """(lateral, depth): (..., 3) unit world axes of the offsets, for g (..., 3) world seen from eye (..., 3)."""
    up = np.asarray(up, float) / np.linalg.norm(up)
    v = np.asarray(g, float) - np.asarray(eye, float)
    v = v - (v @ up)[..., None] * up
    v = v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)
    return np.cross(v, up), v


def pooled(canons, pool: int = POOL) -> np.ndarray:
    """(..., 128, 128) canonical masks (bool or occupancy) -> (..., 128 / pool, 128 / pool) float32: the
    fraction of each ``pool`` x ``pool`` block that is occupied (at 0.5)."""
    c = np.asarray(canons) >= 0.5
    side = ROOT_N // pool
    return c.reshape(c.shape[:-2] + (side, pool, side, pool)).mean(axis=(-3, -1), dtype=np.float32)


def root_inputs(canon, eye, center, h: float, up, pool: int = POOL) -> tuple[np.ndarray, np.ndarray]:
    """The net's inputs for one view: ((1, S, S) float32 mask, S = 128 / ``pool``; (2,) float32 scalars).

    ``canon``: (128, 128) canonical mask (bool or occupancy) on the estimated frame; ``eye``: (3,)
    world camera centre; ``center``: (3,) world, the frame's O; ``h``: the estimated height.
    """
    c = np.asarray(canon, np.float32)
    if c.shape != (ROOT_N, ROOT_N):
        raise InputError(f"root net: the canonical mask is {c.shape}, not {ROOT_N} x {ROOT_N}")
    x = pooled(c, pool)[None]
    up = np.asarray(up, float) / np.linalg.norm(up)
    d = np.asarray(eye, float) - np.asarray(center, float)
    rise = float(d @ up)
    elevation = np.arctan2(rise, np.linalg.norm(d - rise * up))
    return x, np.array([elevation, np.linalg.norm(d) / h / 5.0], np.float32)


def offset_targets(g, g_true, h, eye, up) -> np.ndarray:
    """(K, 2) float32 training targets: (g_true - g) along (lateral, depth), in units of h. ``g``, ``g_true``,
    ``eye``: (K, 3) world; ``h``: (K,) metres."""
    lateral, depth = root_axes(g, eye, up)
    d = (np.asarray(g_true, float) - np.asarray(g, float)) / np.asarray(h, float)[:, None]
    return np.stack([(d * lateral).sum(1), (d * depth).sum(1)], 1).astype(np.float32)


def predict_offsets(model, x, s, batch: int = 512) -> np.ndarray:
    """(K, 2) offsets for inputs ``x`` (K, 1, S, S), ``s`` (K, 2): the mean of the net's offsets for each
    mask and for its mirror image, whose lateral offset is negated back (the net learned both as equally
    likely; on the test split 0.06-0.16 cm closer than the mask alone for the session 9 nets, 0.3 cm for
    the shipped one)."""
    import torch

    was_training = model.training
    model.eval()
    out = []
    with torch.no_grad():
        for i in range(0, len(x), batch):
            xb, sb = torch.from_numpy(np.ascontiguousarray(x[i:i + batch])), torch.from_numpy(s[i:i + batch])
            y = model(torch.cat([xb, xb.flip(-1)]), torch.cat([sb, sb])).numpy()  # one pass for both
            o, m = y[:len(xb)], y[len(xb):]
            out.append(0.5 * (o + m * np.array([-1.0, 1.0], np.float32)))
    model.train(was_training)
    return np.concatenate(out) if out else np.zeros((0, 2), np.float32)


def save_root_net(path, model, cfg: RootNetConfig, meta: dict) -> Path:
    """Write the weights, their config and ``meta`` (data, measurements) to ``path`` atomically."""
    return save_weights(path, model, {"format": FORMAT, "format_version": FORMAT_VERSION, "config": asdict(cfg),
                                      "meta": meta})


def load_root_net(path=None):
    """(model in eval mode, RootNetConfig, meta) from ``path`` (default: the shipped weights)."""
    path = Path(path) if path else WEIGHTS
    blob = load_weights(path, FORMAT, "root net", "studio root net", "root net weights not found")
    try:
        cfg = RootNetConfig(**blob["config"])
        model = build_root_net(cfg)
        model.load_state_dict(blob["state_dict"])
    except (KeyError, TypeError, ValueError, RuntimeError) as e:
        raise InputError(f"{path}: damaged root net ({str(e)[:120]})") from None
    return model.eval(), cfg, blob.get("meta", {})


class RootRefiner:
    """The loaded root net with the mask-shape guard; ``refine`` corrects one view's estimate."""

    def __init__(self, path=None):
        from studio.canonical.ood import MaskShapeModel

        self.model, self.cfg, self.meta = load_root_net(path)
        self.shape = MaskShapeModel.load()

    def offset(self, canon, eye, frame: CanonicalFrame) -> np.ndarray:
        """(2,) predicted (lateral, depth) offset of the true g from ``frame.g``, in units of ``frame.h``:
        flip-averaged (:func:`predict_offsets`)."""
        x, s = root_inputs(canon, eye, frame.center, frame.h, frame.up, self.cfg.pool)
        return predict_offsets(self.model, x[None], s[None])[0].astype(float)

    def refine(self, est: SubjectEstimate, mask, camera: Camera, up) -> SubjectEstimate:
        """``est`` with g moved by the net and h measured again, or ``est`` (``root`` saying why) where
        the mask's shape is unusual or the move would exceed :data:`MAX_SHIFT` h."""
        frame = CanonicalFrame(est.g, est.h, n=ROOT_N, pad=ROOT_PAD, up=np.asarray(up, float))
        canon = canonical_mask(mask, camera, frame) >= 0.5
        if self.shape is not None and self.shape.unusual(canon) is not None:
            return replace(est, root="estimated (unusual mask shape: the learned root is not applied)")
        off = self.offset(canon, camera.center, frame)
        if np.linalg.norm(off) > MAX_SHIFT:
            return replace(est, root=f"estimated (the learned root would move g by {np.linalg.norm(off):.2f} h)")
        lateral, depth = root_axes(est.g, camera.center, up)
        g = est.g + est.h * (off[0] * lateral + off[1] * depth)
        h = height_on_vertical(camera, est.head_px, g, up)
        return replace(est, g=g, h=h if np.isfinite(h) and h > 0 else est.h, root="learned")


_REFINERS: dict[str, RootRefiner] = {}


def refiner(path=None) -> RootRefiner:
    """The :class:`RootRefiner` of ``path`` (default: the shipped weights), loaded once per process."""
    key = str(Path(path) if path else WEIGHTS)
    if key not in _REFINERS:
        _REFINERS[key] = RootRefiner(path)
    return _REFINERS[key]


def learned_frame(mask, camera: Camera, like: CanonicalFrame, like_root: str, floor: Plane | None = None,
                  source: str = "mask") -> CanonicalFrame:
    """The learned root's canonical frame for one view, at ``like``'s N, pad and up; ``like`` itself when
    its root (``like_root``) is already the learned one. The baselines run on it: it raised baseline (b)
    from IoU 0.524 to 0.576 on a learned-root draw of the test split (docs/cnn/README.md)."""
    if like_root == "learned":
        return like
    est = subject_from_mask(mask, camera, floor, like.up, source=source, root="learned")
    return CanonicalFrame(est.g, est.h, n=like.n, pad=like.pad, up=like.up)


def subject_from_mask(mask, camera: Camera, floor: Plane | None = None, up=None, source: str = "mask",
                      root: str = "estimated", weights=None) -> SubjectEstimate:
    """g and h of one view by the definition ``root``: "estimated" (the lowest mask pixels,
    :func:`estimate_subject`) or "learned" (that estimate corrected by the root net)."""
    if root not in ("estimated", "learned"):
        raise InputError(f"{source}: a root from one mask is 'estimated' or 'learned', not {root!r}")
    floor = floor or Plane.floor()
    est = estimate_subject(mask, camera, floor, up, source=source)
    if root == "estimated":
        return est
    up = floor.normal if up is None else np.asarray(up, float) / np.linalg.norm(up)
    return refiner(weights).refine(est, mask, camera, up)
