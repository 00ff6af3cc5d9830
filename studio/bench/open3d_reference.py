"""open3d's ``VoxelGrid.carve_silhouette`` on our grid: the reference the benchmark compares against.

open3d keeps a voxel when any of its 8 corners lands on a mask pixel (bilinear value > 0)
in every camera, and ignores lens distortion.
"""

from __future__ import annotations

import numpy as np

from calib.camera import Camera
from recon.grid import Grid


def open3d_carve(cameras: list[Camera], masks, grid: Grid, keep_outside: bool = True,
                 timings: dict | None = None) -> np.ndarray:
    """Carve with open3d: cameras + (H, W) bool masks -> (nx, ny, nz) bool occupancy on ``grid``.

    ``timings``, if given, receives milliseconds per stage: "dense" (``create_dense``),
    "carve" (the ``carve_silhouette`` calls, images and camera parameters included) and
    "readout" (``get_voxels`` and the Python loop that turns them into the occupancy array).
    """
    import time

    import open3d as o3d

    t0 = time.perf_counter()
    vs = grid.voxel_size
    ext = np.asarray(grid.dims) * vs
    vg = o3d.geometry.VoxelGrid.create_dense(grid.origin, [1.0, 1.0, 1.0], vs, *ext)
    t1 = time.perf_counter()
    for cam, m in zip(cameras, masks):
        params = o3d.camera.PinholeCameraParameters()
        K = cam.K
        params.intrinsic = o3d.camera.PinholeCameraIntrinsic(cam.width, cam.height, K[0, 0], K[1, 1], K[0, 2], K[1, 2])
        params.extrinsic = cam.cam_from_world
        vg.carve_silhouette(o3d.geometry.Image(np.asarray(m, np.float32)), params, keep_voxels_outside_image=keep_outside)
    t2 = time.perf_counter()
    occ = np.zeros(grid.dims, bool)
    idx = np.array([v.grid_index for v in vg.get_voxels()], int).reshape(-1, 3)
    if len(idx):
        occ[idx[:, 0], idx[:, 1], idx[:, 2]] = True
    if timings is not None:
        timings.update(dense=1e3 * (t1 - t0), carve=1e3 * (t2 - t1), readout=1e3 * (time.perf_counter() - t2))
    return occ
