"""Body proportions beyond MakeHuman's sliders: per-bone length and girth scales of the rest pose.

MakeHuman's macro targets keep every body human-proportioned. Characters a studio films in
costume, or stylised ones like RobotExpressive (a head a third of its height, long arms,
big hands), are outside that range; scaling the skeleton's bones in the rest pose gives
training bodies that cover them. A bone's scale is ``length`` along its axis (towards its
first child, or away from its parent for a leaf) and ``girth`` across it; the skeleton's
joints move with their parents' scales, and every vertex follows its bones by its skin
weights (linear blend of the per-bone affine maps), so clothes and hair follow the body.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

# (length, girth) log-uniform ranges per body part, for a reshaped body. Left and right match.
PART_RANGES = {
    "head": ((0.9, 2.0), None),       # None: girth = length (isotropic)
    "neck": ((0.8, 1.4), (0.9, 1.5)),
    "torso": ((0.9, 1.15), (0.85, 1.6)),
    "arm": ((0.85, 1.25), (0.8, 1.5)),
    "hand": ((0.8, 2.0), None),
    "leg": ((0.7, 1.1), (0.8, 1.5)),
    "foot": ((0.8, 1.4), None),
}


def bone_part(name: str) -> str:
    """The body part (a key of ``PART_RANGES``) of a MakeHuman bone name."""
    base = name.split(".")[0]
    if base == "head":
        return "head"
    if base.startswith("neck"):
        return "neck"
    if base.startswith(("upperarm", "lowerarm")):
        return "arm"
    if base == "wrist":
        return "hand"
    if base.startswith(("upperleg", "lowerleg")):
        return "leg"
    if base == "foot":
        return "foot"
    return "torso"  # root, spine, pelvis, clavicle, shoulder


@dataclass(frozen=True)
class Proportions:
    """Length and girth scale per body part (1 = MakeHuman's own); ``{part: (length, girth)}``."""

    scales: dict

    @classmethod
    def identity(cls) -> "Proportions":
        return cls({part: (1.0, 1.0) for part in PART_RANGES})

    def bone_scales(self, bone_names) -> np.ndarray:
        """(B, 2) float (length, girth) of every bone."""
        return np.array([self.scales.get(bone_part(n), (1.0, 1.0)) for n in bone_names], float)


def sample_proportions(rng: np.random.Generator) -> Proportions:
    """Random part scales, each log-uniform in its ``PART_RANGES`` range."""
    def draw(r):
        return float(np.exp(rng.uniform(np.log(r[0]), np.log(r[1]))))

    out = {}
    for part, (length, girth) in PART_RANGES.items():
        lo = draw(length)
        out[part] = (lo, lo if girth is None else draw(girth))
    return Proportions(out)


def bone_axes(heads: np.ndarray, parents: np.ndarray) -> np.ndarray:
    """(B, 3) unit axis of every bone: towards its first child, or from its parent for a leaf.

    heads: (B, 3) float, world, rest-pose joint positions; parents: (B,) int, -1 for the root.
    """
    axes = np.zeros_like(heads)
    for b in range(len(heads)):
        children = np.flatnonzero(parents == b)
        d = heads[children[0]] - heads[b] if len(children) else heads[b] - heads[parents[b]]
        axes[b] = d / max(np.linalg.norm(d), 1e-9)
    return axes


def bone_maps(axes: np.ndarray, scales: np.ndarray) -> np.ndarray:
    """(B, 3, 3) linear part of each bone's scale: ``length`` along its axis, ``girth`` across."""
    outer = axes[:, :, None] * axes[:, None, :]
    eye = np.eye(3)[None]
    return scales[:, 0, None, None] * outer + scales[:, 1, None, None] * (eye - outer)


def reshape_rest(rest: np.ndarray, weights: sp.csr_matrix, heads: np.ndarray, parents: np.ndarray,
                 bone_names, proportions: Proportions) -> tuple[np.ndarray, np.ndarray]:
    """Apply ``proportions`` to a rest pose -> (rest (V, 3), heads (B, 3)), both world.

    rest: (V, 3) float, world, rest-pose vertices; weights: (V, B) skin weights (rows sum
    to 1); heads: (B, 3) float, world, joints; parents: (B,) int, topologically ordered.
    The root joint stays put; a child joint moves by its parent's map of their offset.
    """
    maps = bone_maps(bone_axes(heads, parents), proportions.bone_scales(bone_names))
    new_heads = heads.copy()
    for b in range(len(heads)):
        p = parents[b]
        if p >= 0:
            new_heads[b] = new_heads[p] + maps[p] @ (heads[b] - heads[p])
    out = np.zeros_like(rest)
    w = weights.tocsc()
    for b in range(len(heads)):
        col = w[:, b]
        rows = col.indices
        if len(rows):
            moved = new_heads[b] + (rest[rows] - heads[b]) @ maps[b].T
            out[rows] += col.data[:, None] * moved
    return out, new_heads
