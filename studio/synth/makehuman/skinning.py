"""Linear blend skinning of the MakeHuman body: forward kinematics and the blended vertex transform.

Bones rotate about their rest heads; a bone's world transform is ``x -> Q x + (p - Q h)``
with Q its global rotation, h its rest head and p its posed head (world frame).
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp


def forward_kinematics(local: np.ndarray, heads: np.ndarray, parents: np.ndarray,
                       root_head: np.ndarray) -> np.ndarray:
    """``(B, 3, 4)`` per-bone world transforms.

    local: ``(B, 3, 3)`` rotations relative to the parent (identity = rest pose).
    heads: ``(B, 3)`` rest bone heads, world. parents: ``(B,)`` int, -1 for the root,
    parents before children. root_head: ``(3,)`` posed position of the root's head, world.
    """
    n = len(parents)
    glob = np.empty((n, 3, 3))
    pos = np.empty((n, 3))
    for b in range(n):
        p = parents[b]
        if p < 0:
            glob[b], pos[b] = local[b], root_head
        else:
            glob[b] = glob[p] @ local[b]
            pos[b] = pos[p] + glob[p] @ (heads[b] - heads[p])
    out = np.empty((n, 3, 4))
    out[:, :, :3] = glob
    out[:, :, 3] = pos - np.einsum("bij,bj->bi", glob, heads)
    return out


def skin(weights: sp.csr_matrix, rest: np.ndarray, transforms: np.ndarray) -> np.ndarray:
    """``(V, 3)`` skinned vertices.

    weights: ``(V, B)`` sparse, rows sum to 1. rest: ``(V, 3)`` rest vertices, world.
    transforms: ``(B, 3, 4)`` from :func:`forward_kinematics`.
    """
    blend = (weights @ transforms.reshape(len(transforms), 12)).reshape(-1, 3, 4)
    return np.einsum("vij,vj->vi", blend[:, :, :3], rest) + blend[:, :, 3]


def axis_angle_matrices(rotvec: np.ndarray) -> np.ndarray:
    """``(N, 3, 3)`` rotation matrices from ``(N, 3)`` axis-angle vectors (radians), Rodrigues."""
    theta = np.linalg.norm(rotvec, axis=1)
    axis = rotvec / np.maximum(theta, 1e-12)[:, None]
    x, y, z = axis.T
    k = np.zeros((len(rotvec), 3, 3))
    k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -z, y, -x
    k[:, 1, 0], k[:, 2, 0], k[:, 2, 1] = z, -y, x
    s, c = np.sin(theta)[:, None, None], np.cos(theta)[:, None, None]
    return np.eye(3) + s * k + (1 - c) * (k @ k)


def quat_to_matrices(q: np.ndarray) -> np.ndarray:
    """``(..., 3, 3)`` rotation matrices from ``(..., 4)`` unit quaternions (x, y, z, w)."""
    x, y, z, w = np.moveaxis(q, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)], -2)


def nlerp(q0: np.ndarray, q1: np.ndarray, a: float) -> np.ndarray:
    """``(B, 4)`` normalised linear blend of quaternions (shortest arc), fraction ``a`` in [0, 1]."""
    sign = np.where(np.sum(q0 * q1, axis=-1, keepdims=True) < 0, -1.0, 1.0)
    q = (1 - a) * q0 + a * sign * q1
    return q / np.linalg.norm(q, axis=-1, keepdims=True)
