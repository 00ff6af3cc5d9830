"""Compositing the filmed subject over a render: alpha over with soft edges from the mask.

Renders are linear; RGB frames are sRGB. Blending happens in linear light and the
result is sRGB uint8. A camera with distortion gets its ideal render warped into the
distorted frame first (:func:`studio.render.blender_camera.distort_render`).
"""

from __future__ import annotations

import numpy as np

from calib.errors import InputError

FLAT_SILHOUETTE = (0.18, 0.2, 0.24)  # linear RGB of the stand-in when no RGB frame exists


def srgb_to_linear(rgb8) -> np.ndarray:
    """(H, W, 3) uint8 sRGB -> (H, W, 3) float32 linear."""
    x = np.asarray(rgb8, np.float32) / 255.0
    return np.where(x <= 0.04045, x / 12.92, ((x + 0.055) / 1.055) ** 2.4).astype(np.float32)


def soft_alpha(mask, feather_px: float = 0.7) -> np.ndarray:
    """(H, W) mask (uint8 0/255, bool or float 0..1) -> (H, W) float32 alpha with soft edges.

    A binary mask is blurred by a Gaussian of ``feather_px`` pixels so its edge is
    anti-aliased; a mask that already has intermediate values (a matte) is used as is.
    """
    import cv2

    m = np.asarray(mask)
    a = m.astype(np.float32) / (255.0 if m.dtype == np.uint8 else 1.0)
    binary = np.isin(np.unique(a), (0.0, 1.0)).all()
    if binary and feather_px > 0:
        a = cv2.GaussianBlur(a, (0, 0), feather_px)
    return np.clip(a, 0.0, 1.0)


def composite(render, mask, rgb=None, feather_px: float = 0.7) -> np.ndarray:
    """The subject over the render: (H, W, >=3) float linear render, (H, W) mask,
    optional (H, W, 3) uint8 sRGB frame -> (H, W, 3) float linear.

    Without ``rgb`` the subject is a flat silhouette of :data:`FLAT_SILHOUETTE`.
    """
    bg = np.asarray(render, np.float32)[..., :3]
    if np.asarray(mask).shape != bg.shape[:2]:
        raise InputError(f"composite: mask is {np.asarray(mask).shape}, render is {bg.shape[:2]}")
    alpha = soft_alpha(mask, feather_px)[..., None]
    if rgb is None:
        fg = np.broadcast_to(np.asarray(FLAT_SILHOUETTE, np.float32), bg.shape)
    else:
        if np.asarray(rgb).shape[:2] != bg.shape[:2]:
            raise InputError(f"composite: RGB frame is {np.asarray(rgb).shape[:2]}, render is {bg.shape[:2]}")
        fg = srgb_to_linear(np.asarray(rgb)[..., :3])
    return fg * alpha + bg * (1.0 - alpha)
