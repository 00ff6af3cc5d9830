"""Synthetic ChArUco views: the printed board as a known camera sees it (for tests and checks)."""

from __future__ import annotations

import numpy as np

from calib.camera import Camera
from calib.charuco import WORLD_FROM_BOARD, BoardSpec


def board_texture(spec: BoardSpec, px_per_m: float = 4000.0, margin_m: float = 0.01) -> np.ndarray:
    """(H, W) uint8: the printed board with a white margin of ``margin_m`` metres.

    Texture pixel (i, j)'s centre is the board point ((j + 0.5) / px_per_m - margin_m,
    (i + 0.5) / px_per_m - margin_m, 0) in OpenCV's board frame.
    """
    w, h = spec.size_m
    m = int(round(margin_m * px_per_m))
    size = (int(round(w * px_per_m)) + 2 * m, int(round(h * px_per_m)) + 2 * m)
    return spec.board().generateImage(size, marginSize=m, borderBits=1)


def _sample_rays(camera: Camera, supersample: int) -> np.ndarray:
    """(H*s * W*s, 3) float, camera frame: rays through s x s sub-pixel samples per pixel."""
    w, h = camera.image_size
    offs = (np.arange(supersample) + 0.5) / supersample - 0.5  # pixel-centre convention
    u = (np.arange(w)[:, None] + offs[None, :]).ravel()
    v = (np.arange(h)[:, None] + offs[None, :]).ravel()
    uu, vv = np.meshgrid(u, v)
    return np.c_[camera.undistort_points(np.c_[uu.ravel(), vv.ravel()]), np.ones(uu.size)]


def render_board_views(spec: BoardSpec, camera: Camera, world_from_boards, *, supersample: int = 2,
                       background: int = 100, px_per_m: float = 4000.0, margin_m: float = 0.01):
    """List of (H, W) uint8: what ``camera`` (distortion included) sees of each board pose.

    Args:
        world_from_boards: iterable of (4, 4) float, the board's OpenCV frame -> world (OpenCV's
            board frame has y down the print and z into it; ``charuco.WORLD_FROM_BOARD``
            relates it to the calibration's world).
        supersample: samples per pixel side (box-filtered), to limit aliasing.
    """
    import cv2

    tex = board_texture(spec, px_per_m, margin_m)
    rays = _sample_rays(camera, supersample)
    w, h = camera.image_size
    shape = (h * supersample, w * supersample)
    m = margin_m * px_per_m
    out = []
    for T in world_from_boards:
        board_from_cam = np.linalg.inv(camera.cam_from_world @ np.asarray(T, float))
        o, M = board_from_cam[:3, 3], board_from_cam[:3, :3]
        d = [rays[:, 0] * M[i, 0] + rays[:, 1] * M[i, 1] + rays[:, 2] * M[i, 2] for i in range(3)]
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = -o[2] / d[2]  # the ray meets the board plane z = 0 at o + lam d
        mx = ((o[0] + lam * d[0]) * px_per_m + (m - 0.5)).astype(np.float32)
        my = ((o[1] + lam * d[1]) * px_per_m + (m - 0.5)).astype(np.float32)
        behind = ~(lam > 0)
        mx[behind], my[behind] = -1e6, -1e6
        big = cv2.remap(tex, mx.reshape(shape), my.reshape(shape), cv2.INTER_LINEAR,
                        borderMode=cv2.BORDER_CONSTANT, borderValue=background)
        out.append(cv2.resize(big, (w, h), interpolation=cv2.INTER_AREA))
    return out


def render_board_view(spec: BoardSpec, camera: Camera, world_from_board, **kwargs) -> np.ndarray:
    """(H, W) uint8: one view, see :func:`render_board_views`."""
    return render_board_views(spec, camera, [world_from_board], **kwargs)[0]


def board_pose(center, normal_tilt_deg=(0.0, 0.0), spin_deg: float = 0.0, spec: BoardSpec = BoardSpec()):
    """(4, 4) world_from_board for a board whose centre is at ``center`` (3,) world.

    The untilted board lies face up in the world's z = ``center[2]`` plane; it is then spun
    about world z by ``spin_deg`` and tilted about world x and y by ``normal_tilt_deg``.
    """
    import cv2

    ax, ay = np.radians(normal_tilt_deg)
    R_tilt = cv2.Rodrigues(np.array([ax, ay, 0.0]))[0] @ cv2.Rodrigues(np.array([0, 0, np.radians(spin_deg)]))[0]
    R = R_tilt @ WORLD_FROM_BOARD
    w, h = spec.size_m
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = np.asarray(center, float) - R @ np.array([w / 2, h / 2, 0.0])
    return T
