"""Multi-camera extrinsics from a board seen by several cameras at shared instants.

Input: per camera, per instant, the board's pose ``cam_from_board`` (4, 4) and the board
corners it saw. The world is the board at a reference instant (times a fixed rotation);
poses are chained through shared instants, then all camera and board poses are refined
together by minimising the reprojection error (intrinsics held fixed).
"""

from __future__ import annotations

import numpy as np

from calib.errors import CalibError

FD_STEP = 1e-7  # radians / metres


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
    from scipy.optimize import least_squares

    cam_names = list(cams)
    free = [k for k in boards if k != reference]
    # Parameter block of each camera and free board: 6 numbers (small rotation, translation).
    block = {("cam", c): 6 * i for i, c in enumerate(cam_names)}
    block.update({("board", k): 6 * (len(cam_names) + i) for i, k in enumerate(free)})
    x0 = np.zeros(6 * len(block))

    def poses(x, cam, k):
        Tc = _perturbed(cams[cam], x[block["cam", cam]: block["cam", cam] + 6])
        Tb = boards[k] if k == reference else _perturbed(boards[k], x[block["board", k]: block["board", k] + 6])
        return Tc, Tb

    def residual(x, i):
        cam, k, pts, pix = observations[i]
        Tc, Tb = poses(x, cam, k)
        return _reprojection(Tc @ Tb, pts, pix, *intrinsics[cam])

    rows, r0 = [], 0
    for o in observations:
        rows.append(slice(r0, r0 + 2 * len(o[2])))
        r0 += 2 * len(o[2])

    def residuals(x):
        return np.concatenate([residual(x, i) for i in range(len(observations))])

    def jacobian(x):  # forward differences, each block touching only its own observations
        J = np.zeros((r0, x.size))
        for i, (cam, k, _, _) in enumerate(observations):
            base = residual(x, i)
            for key in [("cam", cam)] + ([("board", k)] if k != reference else []):
                for j in range(block[key], block[key] + 6):
                    xp = x.copy()
                    xp[j] += FD_STEP
                    J[rows[i], j] = (residual(xp, i) - base) / FD_STEP
        return J

    sol = least_squares(residuals, x0, jac=jacobian, loss="huber", f_scale=loss_scale, method="trf",
                        x_scale="jac", tr_solver="lsmr", max_nfev=200)
    r = residuals(sol.x).reshape(-1, 2)
    rms = float(np.sqrt(np.mean(np.sum(r * r, axis=1))))
    out_cams = {c: _perturbed(cams[c], sol.x[block["cam", c]: block["cam", c] + 6]) for c in cam_names}
    out_boards = {k: poses(sol.x, cam_names[0], k)[1] for k in boards}
    return out_cams, out_boards, rms


def _reprojection(cam_from_board, pts, pix, K, dist) -> np.ndarray:
    """(2N,) float: projected minus observed pixels of board points (N, 3) board frame."""
    import cv2

    rvec = cv2.Rodrigues(cam_from_board[:3, :3])[0]
    uv, _ = cv2.projectPoints(pts, rvec, cam_from_board[:3, 3], K, dist)
    return (uv.reshape(-1, 2) - pix).ravel()
