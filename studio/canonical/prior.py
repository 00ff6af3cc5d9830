"""Baseline (b)'s shadows as a CNN input (``ModelConfig.prior``; not in the paper).

A model with ``prior`` reads the inflated-silhouette shadow of
:mod:`studio.canonical.baseline_inflate` as its last input channel, so it starts from a
shadow that has the subject's own outline and refines it. For dataset splits the priors
are computed once per shard and cached beside it as ``prior_<shard>.npz`` (packed bits,
with the thickness they were made with and a digest of the entries' inputs; a cache
whose thickness or inputs differ, e.g. after ``studio synth dataset --force``, is remade).
"""

from __future__ import annotations

import numpy as np

from calib.fileio import atomic_path
from studio.canonical.baseline_inflate import THICKNESS
from studio.canonical.data import Split, inflated_split
from studio.console import progress


def entry_priors(split: Split, idx, pad: float, thickness: float = THICKNESS) -> np.ndarray:
    """(K, N, N) bool baseline (b) shadows of entries ``idx`` (K,) of ``split``."""
    return inflated_split(split, idx, pad, thickness) > 0.5


def inputs_digest(split, idx) -> str:
    """A digest of what the priors of entries ``idx`` are made from (masks, cameras, lights)."""
    import hashlib

    h = hashlib.blake2b(digest_size=16)
    for key in ("canon", "light", "K", "R", "t", "g", "h"):
        h.update(np.ascontiguousarray(split.arrays[key][idx]).tobytes())
    return h.hexdigest()


def _cached(path, digest: str, thickness: float):
    """The packed priors in ``path`` if they were made from ``digest`` with ``thickness``, else None."""
    if not path.is_file():
        return None
    try:
        with np.load(path) as z:
            if str(z["digest"]) == digest and float(z["thickness"]) == thickness:
                return z["prior"]
    except (OSError, ValueError, KeyError):
        pass
    return None


def attach_priors(split, pad: float, thickness: float = THICKNESS) -> None:
    """Put every entry's packed prior in ``split.arrays["prior"]``, computing missing shards' once."""
    shard = split.arrays["shard"]
    ids = np.unique(shard)
    parts = []
    for s in progress(ids, total=len(ids), description=f"priors for {split.name}"):
        idx = np.flatnonzero(shard == s)
        path = split.root / split.name / f"prior_{int(s):05d}.npz"
        digest = inputs_digest(split, idx)
        packed = _cached(path, digest, thickness)
        if packed is None:
            packed = np.packbits(entry_priors(split, idx, pad, thickness), axis=-1)
            with atomic_path(path) as tmp, open(tmp, "wb") as fh:
                np.savez_compressed(fh, prior=packed, thickness=np.float64(thickness), digest=np.str_(digest))
        parts.append((idx, packed))
    out = np.zeros((len(shard),) + parts[0][1].shape[1:], np.uint8)
    for idx, packed in parts:
        out[idx] = packed
    split.arrays["prior"] = out
