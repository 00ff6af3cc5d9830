"""Network inputs and targets from dataset entries (and from live masks at run time).

Channels (all N x N, values in [-1, 1]): the canonical mask, then the illumination
maps of the chosen variant (:mod:`studio.canonical.illumination`), then, for models
with ``prior``, baseline (b)'s shadow (:mod:`studio.canonical.prior`). The target is the
canonical shadow in [-1, 1]; a prediction ``p`` in [-1, 1] means occupancy ``(p + 1) / 2``.
"""

from __future__ import annotations

import numpy as np

from studio.canonical.illumination import CAMERA_DISC_RAD, disc_map, illumination_channels


def to_signed(x) -> np.ndarray:
    """[0, 1] (or bool) -> [-1, 1] float32."""
    return np.asarray(x, np.float32) * 2.0 - 1.0


def to_occupancy(y) -> np.ndarray:
    """[-1, 1] network output -> [0, 1] occupancy."""
    return np.clip((np.asarray(y, np.float32) + 1.0) * 0.5, 0.0, 1.0)


def forward(model, x: np.ndarray, device: str = "cpu", flip: bool = False) -> np.ndarray:
    """(B, C, N, N) float32 canonical inputs -> (B, N, N) float32 occupancy in [0, 1].

    ``flip``: horizontal-flip test-time averaging. The mirrored inputs are predicted too (the
    mask mirrors, and so does the illumination map's longitude, which grows with the column),
    mirrored back, and the two occupancies averaged, at twice the cost.
    """
    import torch

    xs = np.concatenate([x, x[..., ::-1]]) if flip else x
    with torch.no_grad():
        y = to_occupancy(model(torch.from_numpy(np.ascontiguousarray(xs)).to(device)).cpu().numpy()[:, 0])
    return 0.5 * (y[:len(x)] + y[len(x):, :, ::-1]) if flip else y


def batch_inputs(split, idx, variant: str = "light", flip=None, prior: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Entries ``idx`` of a :class:`studio.canonical.data.Split` -> ((B, C, N, N) inputs, (B, 1, N, N) targets).

    ``flip`` (B,) bool mirrors entries left-right (mask, shadow and light longitude
    together, which is a valid scene mirror). ``prior`` appends the split's ``prior``
    masks (:func:`studio.canonical.prior.attach_priors`).
    """
    canon = split.masks("canon", idx)
    illum = split.masks("illum", idx)
    chans = [canon[:, None], illum[:, None]]
    if variant == "light+camera":
        n = split.n
        cam = np.stack([disc_map(n, 0.0, e, CAMERA_DISC_RAD) for e in split.arrays["camera_elevation"][idx]])
        chans.append(cam[:, None])
    if prior:
        chans.append(split.masks("prior", idx)[:, None])
    x = to_signed(np.concatenate(chans, axis=1))
    y = to_signed(split.masks("shadow", idx)[:, None])
    if flip is not None and np.any(flip):
        x[flip] = x[flip][..., ::-1]
        y[flip] = y[flip][..., ::-1]
    return np.ascontiguousarray(x), np.ascontiguousarray(y)


def live_inputs(canonical_mask, geom, n: int, variant: str = "light", prior=None) -> np.ndarray:
    """(N, N) canonical mask in [0, 1] and a LightGeometry -> (C, N, N) network input.

    ``prior``: (N, N) baseline (b) shadow in [0, 1], appended for models with ``prior``.
    """
    chans = [np.asarray(canonical_mask, np.float32)[None], illumination_channels(geom, n, variant)]
    if prior is not None:
        chans.append(np.asarray(prior, np.float32)[None])
    return to_signed(np.concatenate(chans))
