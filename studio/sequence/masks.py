"""Decoded mask files -> boolean silhouettes (subject = nonzero, see the sequence format).

A mask is *binary* when it holds at most one nonzero value besides 0 (0/255, 0/1,
all 0, ...); its subject is then every nonzero pixel. Anything else (grey edges from
antialiasing or a lossy codec) is thresholded: subject = value > 127 (on the 8-bit
scale; 16-bit files are scaled by 257).
"""

from __future__ import annotations

import numpy as np

THRESHOLD = 127


def mask_channel(raw: np.ndarray) -> np.ndarray:
    """(H, W) channel of a decoded mask: grey as is, RGBA -> alpha, RGB/BGR -> max over channels.

    Args:
        raw: (H, W) or (H, W, C) uint8/uint16, as decoded.
    """
    if raw.ndim == 2:
        return raw
    if raw.shape[2] == 4:
        return raw[:, :, 3]
    return raw.max(axis=2)


def is_binary(channel: np.ndarray) -> bool:
    """True when (H, W) ``channel`` holds 0 and at most one other value."""
    if channel.dtype == np.uint8:
        values = np.flatnonzero(np.bincount(channel.ravel(), minlength=256))
    else:
        values = np.unique(channel)
    return len(values) == 1 or (len(values) == 2 and values[0] == 0)


def to_mask(raw: np.ndarray, force_threshold: bool = False) -> tuple[np.ndarray, bool]:
    """A decoded mask -> ((H, W) bool silhouette, whether it had to be thresholded).

    Args:
        raw: (H, W) or (H, W, C) uint8/uint16, as decoded.
        force_threshold: threshold at 127 without the binary test (video masks,
            whose codec always leaves grey edges); the flag returned is then False.
    """
    channel = mask_channel(raw)
    scale = 257 if channel.dtype == np.uint16 else 1
    if force_threshold:
        return channel > THRESHOLD * scale, False
    if is_binary(channel):
        return channel > 0, False
    return channel > THRESHOLD * scale, True
