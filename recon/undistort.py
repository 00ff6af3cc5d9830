"""Turn a distorted camera and its mask into an equivalent ideal pinhole camera and mask, once.

The ideal camera keeps the focal lengths and rotation; its canvas is grown (and its
principal point shifted) so that every pixel of the distorted image lands on it.
Canvas pixels that come from outside the real image get the outside policy's value.
"""

from __future__ import annotations

import numpy as np

from calib.camera import Camera

MAX_GROWTH = 2.0


def ideal_view(camera: Camera, mask, outside_value: bool = True) -> tuple[Camera, np.ndarray]:
    """(camera, (H, W) bool mask) -> (pinhole camera, (H', W') bool mask) that carve the same space.

    The pinhole camera and the remap tables depend on the camera only: they are made once per camera
    (:func:`_ideal_maps`, cached) and each call only remaps the mask.
    """
    mask = np.asarray(mask, bool)
    if not camera.has_distortion:
        return camera, mask
    import cv2

    key = _camera_key(camera)
    if key not in _MAPS:
        if len(_MAPS) >= 64:
            _MAPS.pop(next(iter(_MAPS)))
        _MAPS[key] = _ideal_maps(camera)
    pinhole, mx, my = _MAPS[key]
    out = cv2.remap(mask.view(np.uint8), mx, my, cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT,
                    borderValue=2)
    return pinhole, np.where(out == 2, outside_value, out > 0)


def _camera_key(camera: Camera) -> tuple:
    """Everything :func:`_ideal_maps` reads from ``camera``, hashable."""
    return (camera.name, tuple(camera.image_size), np.asarray(camera.K, float).tobytes(),
            np.asarray(camera.R, float).tobytes(), np.asarray(camera.t, float).tobytes(),
            np.asarray(camera.dist, float).tobytes())


_MAPS: dict = {}  # _camera_key -> _ideal_maps (a few dozen cameras at most)


def _ideal_maps(camera: Camera) -> tuple[Camera, np.ndarray, np.ndarray]:
    """The ideal pinhole camera of a distorted ``camera`` and, for each of its canvas pixels, where it
    lies in the distorted image ((H', W') float32 x and y maps for ``cv2.remap``)."""
    w, h = camera.image_size
    s = np.linspace(0, 1, 64)
    border = np.concatenate([np.c_[s * (w - 1), np.zeros_like(s)], np.c_[s * (w - 1), np.full_like(s, h - 1)],
                             np.c_[np.zeros_like(s), s * (h - 1)], np.c_[np.full_like(s, w - 1), s * (h - 1)]])
    ideal = camera.undistort_pixels(border)
    lo = np.floor(ideal.min(0)) - 1
    hi = np.ceil(ideal.max(0)) + 1
    lo = np.maximum(lo, [-(MAX_GROWTH - 1) / 2 * w, -(MAX_GROWTH - 1) / 2 * h])
    hi = np.minimum(hi, [(MAX_GROWTH + 1) / 2 * w, (MAX_GROWTH + 1) / 2 * h])
    K = camera.K.copy()
    K[0, 2] -= lo[0]
    K[1, 2] -= lo[1]
    size = (int(hi[0] - lo[0]), int(hi[1] - lo[1]))
    pinhole = Camera(K=K, R=camera.R, t=camera.t, image_size=size, dist=np.zeros(5), name=camera.name)
    uu, vv = np.meshgrid(np.arange(size[0], dtype=float), np.arange(size[1], dtype=float))
    xy = (np.c_[uu.ravel(), vv.ravel(), np.ones(uu.size)] @ np.linalg.inv(K).T)[:, :2]
    src = camera._apply_K(camera.distort_normalized(xy)).astype(np.float32)
    mx, my = src[:, 0].reshape(uu.shape), src[:, 1].reshape(uu.shape)
    mx.flags.writeable = False
    my.flags.writeable = False
    return pinhole, mx, my


def project_points(camera: Camera, points) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(N, 3) world -> (u (N,), v (N,), z (N,)): pixels and depth, like ``camera.project_with_depth``
    (the same numbers to rounding), a few times faster for a camera without distortion
    (:func:`project_columns`). Points at or behind the camera (z <= 1e-12) get NaN pixels."""
    p = np.asarray(points, float).reshape(-1, 3)
    if camera.has_distortion:
        uv, z = camera.project_with_depth(p)
        return uv[:, 0], uv[:, 1], z
    return project_columns(camera, np.ascontiguousarray(p.T))


def project_columns(camera: Camera, xyz) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(3, N) world coordinates as rows (x, y, z) -> (u, v, z) as :func:`project_points`.

    For a camera without distortion: u z, v z and z are the rows of the projection matrix
    K [R | t] applied to the points, as three multiply-adds per row on contiguous arrays (faster
    than an (N, 3) x (3, 3) product). Give a distorted camera to :func:`project_points` instead.
    """
    x, y, z = np.asarray(xyz, float)
    if camera.has_distortion:
        return project_points(camera, np.stack([x, y, z], axis=1))
    P = camera.K @ np.c_[camera.R, camera.t]
    rows = []
    for a, b, c, d in P:
        r = x * a
        r += y * b
        r += z * c
        r += d
        rows.append(r)
    hu, hv, depth = rows
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / depth
    inv[~(depth > 1e-12)] = np.nan
    hu *= inv
    hv *= inv
    return hu, hv, depth
