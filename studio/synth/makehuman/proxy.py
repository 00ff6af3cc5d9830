"""Clothes and hair proxies: MakeHuman .mhclo bindings fitted to a morphed body.

Each proxy vertex is a barycentric sum of three base-mesh vertices plus an offset scaled
per axis by reference-vertex distances (MakeHuman's proxy fitting). Fitting happens in
the rest pose, in MakeHuman's mesh frame (dm, Y up); the proxy then skins with the weights
of its reference vertices, blended by the same barycentric weights.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .assets import proxy_data


def axis_scales(base: np.ndarray, proxy: dict) -> np.ndarray:
    """``(3,)`` per-axis offset scale: |base[a].x - base[b].x| / den for x, y, z."""
    refs = proxy["scale_refs"].astype(np.int64)
    return np.abs(base[refs[:, 0], [0, 1, 2]] - base[refs[:, 1], [0, 1, 2]]) / proxy["scale_den"]


def fit_proxy(base: np.ndarray, name: str) -> np.ndarray:
    """``(N, 3)`` rest vertices of proxy ``name`` on base-mesh vertices ``base`` (19158, 3), dm, Y up."""
    p = proxy_data(name)
    refs = p["refs"].astype(np.int64)
    w = p["weights"].astype(np.float64)
    return np.einsum("nk,nkd->nd", w, base[refs]) + p["offsets"] * axis_scales(base, p)


def proxy_weights(name: str, skin: sp.csr_matrix) -> sp.csr_matrix:
    """``(N, B)`` skin weights of proxy ``name``: its refs' rows of ``skin`` (19158, B), blended."""
    p = proxy_data(name)
    refs = p["refs"].astype(np.int64)
    n = len(refs)
    bary = sp.csr_matrix((p["weights"].astype(np.float64).ravel(),
                          (np.repeat(np.arange(n), 3), refs.ravel())), shape=(n, skin.shape[0]))
    w = (bary @ skin).tocsr()
    w.data[w.data < 0] = 0.0                      # slightly negative barycentrics
    w.eliminate_zeros()
    return sp.diags(1.0 / np.maximum(np.asarray(w.sum(1)).ravel(), 1e-12)) @ w


def proxy_faces(name: str) -> np.ndarray:
    """``(T, 3) int64`` triangles of proxy ``name`` (indices into its own vertices)."""
    return proxy_data(name)["faces"].astype(np.int64)


def deleted_verts(names: tuple[str, ...]) -> np.ndarray:
    """``(D,) int64`` base vertices hidden under the given proxies (MakeHuman delete_verts)."""
    parts = [proxy_data(n)["delete_verts"].astype(np.int64) for n in names]
    return np.unique(np.concatenate(parts)) if parts else np.zeros(0, np.int64)
