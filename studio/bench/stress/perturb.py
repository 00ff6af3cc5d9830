"""The perturbations of ``studio stress``: masks and calibrations made wrong by a known amount.

Masks are ``(H, W) bool`` camera images (subject = True). Every random perturbation takes its
own ``numpy.random.Generator``, so a sweep is reproducible from its seed. Cameras follow
:mod:`calib.camera`; a perturbed camera keeps its name and image size.
"""

from __future__ import annotations

import numpy as np

from calib.camera import Camera


def _disc(radius: int) -> np.ndarray:
    import cv2

    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))


def erode_dilate(mask, px: int) -> np.ndarray:
    """``mask`` grown by ``px`` pixels (a disc), or shrunk by ``-px`` when ``px`` < 0."""
    import cv2

    m = np.asarray(mask, bool).astype(np.uint8)
    if px == 0:
        return m.astype(bool)
    op = cv2.dilate if px > 0 else cv2.erode
    return op(m, _disc(abs(int(px)))).astype(bool)


def holes(mask, fraction: float, rng: np.random.Generator, radius_frac: float = 0.03) -> np.ndarray:
    """``mask`` with random round holes punched inside it until about ``fraction`` of its area is gone.

    Each hole's radius is ``radius_frac`` of the mask's height (at least 1 pixel); the centres
    are drawn among the mask's pixels.
    """
    import cv2

    m = np.asarray(mask, bool).copy()
    ys, xs = np.nonzero(m)
    if fraction <= 0 or ys.size == 0:
        return m
    r = max(1, int(round(radius_frac * (ys.max() - ys.min() + 1))))
    target, area = (1.0 - fraction) * ys.size, ys.size
    cut = np.zeros(m.shape, np.uint8)
    for _ in range(10_000):
        if area <= target:
            break
        i = rng.integers(ys.size)
        cv2.circle(cut, (int(xs[i]), int(ys[i])), r, 1, -1)
        area = int((m & ~cut.astype(bool)).sum())
    return m & ~cut.astype(bool)


def ragged(mask, amplitude_px: float, rng: np.random.Generator, scale_px: float = 4.0) -> np.ndarray:
    """``mask`` with its boundary moved in and out by smooth noise of about ``amplitude_px`` pixels.

    The signed distance to the boundary plus a Gaussian-smoothed random field (correlation length
    ``scale_px``, standard deviation ``amplitude_px``) is thresholded at zero: a matting or keying
    error, not a uniform shift.
    """
    import cv2

    m = np.asarray(mask, bool)
    if amplitude_px <= 0 or not m.any():
        return m.copy()
    u8 = m.astype(np.uint8)
    signed = cv2.distanceTransform(u8, cv2.DIST_L2, 3) - cv2.distanceTransform(1 - u8, cv2.DIST_L2, 3)
    noise = cv2.GaussianBlur(rng.standard_normal(m.shape).astype(np.float32), (0, 0), scale_px)
    noise *= amplitude_px / max(float(noise.std()), 1e-9)
    return (signed + noise) > 0


def cut_limb(mask, fraction: float) -> np.ndarray:
    """``mask`` with a limb missed: the pixels within ``fraction`` of its height of its extremity
    farthest from its centroid (a foot, a hand, the head) cut away."""
    m = np.asarray(mask, bool).copy()
    ys, xs = np.nonzero(m)
    if fraction <= 0 or ys.size == 0:
        return m
    cy, cx = ys.mean(), xs.mean()
    i = int(np.argmax((ys - cy) ** 2 + (xs - cx) ** 2))
    r = fraction * (ys.max() - ys.min() + 1)
    yy, xx = np.ogrid[: m.shape[0], : m.shape[1]]
    m[(yy - ys[i]) ** 2 + (xx - xs[i]) ** 2 <= r * r] = False
    return m


def _random_axis(rng: np.random.Generator) -> np.ndarray:
    v = rng.standard_normal(3)
    return v / np.linalg.norm(v)


def rotated(camera: Camera, degrees: float, rng: np.random.Generator) -> Camera:
    """``camera`` turned by ``degrees`` about a random axis through its centre (the centre stays)."""
    from scipy.spatial.transform import Rotation

    dR = Rotation.from_rotvec(np.radians(degrees) * _random_axis(rng)).as_matrix()
    R = dR @ camera.R
    return camera.replace(R=R, t=-R @ camera.center)


def translated(camera: Camera, metres: float, rng: np.random.Generator) -> Camera:
    """``camera`` with its centre moved by ``metres`` in a random direction (its orientation kept)."""
    c = camera.center + metres * _random_axis(rng)
    return camera.replace(t=-camera.R @ c)


def focal_scaled(camera: Camera, factor: float) -> Camera:
    """``camera`` with both focal lengths multiplied by ``factor`` (the principal point kept)."""
    K = camera.K.copy()
    K[0, 0] *= factor
    K[1, 1] *= factor
    K[0, 1] *= factor
    return camera.replace(K=K)
