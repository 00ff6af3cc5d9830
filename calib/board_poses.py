"""Multi-camera extrinsics from a board seen by several cameras at shared instants.

Input: per camera, per instant, the board's pose ``cam_from_board`` (4, 4) and the board
corners it saw. The world is the board at a reference instant (times a fixed rotation);
poses are chained through shared instants, then all camera and board poses are refined
together by minimising the reprojection error (intrinsics held fixed).
"""

from __future__ import annotations

import numpy as np

from calib.errors import CalibError


def _inv(T: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


def chain_poses(cam_from_board: dict[str, dict[str, np.ndarray]], reference: str,
                world_from_board_ref: np.ndarray):
    """Initial poses by walking the camera-instant graph from the reference instant.

    Args:
        cam_from_board: camera -> instant -> (4, 4) board -> camera transform.
        reference: the instant whose board defines the world.
        world_from_board_ref: (4, 4) the board frame at ``reference`` in the world.

    Returns:
        (camera -> (4, 4) cam_from_world, instant -> (4, 4) world_from_board).
    """
    boards = {reference: world_from_board_ref}
    cams: dict[str, np.ndarray] = {}
    changed = True
    while changed:
        changed = False
        for cam, views in cam_from_board.items():
            if cam not in cams:
                shared = [k for k in views if k in boards]
                if shared:
                    cams[cam] = views[shared[0]] @ _inv(boards[shared[0]])
                    changed = True
            if cam in cams:
                for k, T in views.items():
                    if k not in boards:
                        boards[k] = _inv(cams[cam]) @ T
                        changed = True
    lost = [c for c in cam_from_board if c not in cams]
    if lost:
        raise CalibError(f"cameras {', '.join(lost)} share no board view with the reference instant "
                         f"{reference!r}, directly or through other cameras")
    return cams, boards


def _perturbed(T0: np.ndarray, p: np.ndarray) -> np.ndarray:
    """(4, 4) ``T0`` moved by a small motion ``p`` (6,) = (rotation vector, translation).

    Poses are optimised as increments on their initial values, so no pose sits at the
    Rodrigues singularity (a board flipped by WORLD_FROM_BOARD is a 180 degree rotation).
    """
    import cv2

    D = np.eye(4)
    D[:3, :3] = cv2.Rodrigues(np.asarray(p[:3], float).reshape(3, 1))[0]
    D[:3, 3] = p[3:6]
    return D @ T0


def refine_poses(cams, boards, observations, intrinsics, reference: str, loss_scale: float = 1.0):
    """Bundle-adjust camera and board poses (not the reference board) on reprojection error.

    Args:
        cams: camera -> (4, 4) cam_from_world (initial).
        boards: instant -> (4, 4) world_from_board (initial).
        observations: list of (camera, instant, (N, 3) board points, (N, 2) pixels).
        intrinsics: camera -> ((3, 3) K, (D,) dist), held fixed.
        reference: the instant whose board stays fixed (it defines the world).

    Returns:
        (cams, boards, rms_px) refined, with the RMS reprojection error over all corners.
    """
    import cv2
    from scipy.optimize import least_squares
    from scipy.sparse import lil_matrix

    cam_names = list(cams)
    free = [k for k in boards if k != reference]
    ci = {c: i for i, c in enumerate(cam_names)}
    bi = {k: len(cam_names) + i for i, k in enumerate(free)}
    x0 = np.zeros(6 * (len(cam_names) + len(free)))

    def pose_cam(x, c):
        return _perturbed(cams[c], x[6 * ci[c]: 6 * ci[c] + 6])

    def pose_board(x, k):
        return boards[k] if k == reference else _perturbed(boards[k], x[6 * bi[k]: 6 * bi[k] + 6])

    def residuals(x):
        out = []
        for cam, k, pts, pix in observations:
            T = pose_cam(x, cam) @ pose_board(x, k)
            rvec = cv2.Rodrigues(T[:3, :3])[0]
            K, dist = intrinsics[cam]
            uv, _ = cv2.projectPoints(pts, rvec, T[:3, 3], K, dist)
            out.append((uv.reshape(-1, 2) - pix).ravel())
        return np.concatenate(out)

    n_res = sum(2 * len(o[2]) for o in observations)
    sparsity = lil_matrix((n_res, x0.size), dtype=int)
    row = 0
    for cam, k, pts, _ in observations:
        rows = slice(row, row + 2 * len(pts))
        sparsity[rows, 6 * ci[cam]: 6 * ci[cam] + 6] = 1
        if k != reference:
            sparsity[rows, 6 * bi[k]: 6 * bi[k] + 6] = 1
        row += 2 * len(pts)
    sol = least_squares(residuals, x0, jac_sparsity=sparsity, loss="huber", f_scale=loss_scale,
                        x_scale="jac", method="trf")
    r = residuals(sol.x).reshape(-1, 2)
    rms = float(np.sqrt(np.mean(np.sum(r * r, axis=1))))
    return ({c: pose_cam(sol.x, c) for c in cam_names}, {k: pose_board(sol.x, k) for k in boards}, rms)
