"""Check that a synthetic sequence is self-consistent: truth meshes re-project onto its masks.

For every camera and frame, reload calib.json and the truth PLY (:func:`recon.mesh.read_ply`,
which reads with trimesh, not with the writer's code), project the mesh with
``cv2.projectPoints`` (not :class:`calib.camera.Camera`), fill its triangles and compare
with the written mask PNG by IoU.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from calib.errors import InputError
from calib.io import load_calib
from recon.mesh import read_ply
from recon.raster import rasterize_triangles
from reports.metrics import iou


def _project_cv2(vertices, cam) -> np.ndarray:
    """(V, 3) world -> (V, 2) pixels through OpenCV's own projection (with distortion)."""
    import cv2

    rvec, _ = cv2.Rodrigues(cam.R)
    uv, _ = cv2.projectPoints(np.asarray(vertices, np.float64).reshape(-1, 1, 3), rvec, cam.t, cam.K, cam.dist)
    return uv.reshape(-1, 2)


def reprojection_iou(seq_dir) -> dict[str, np.ndarray]:
    """Camera name -> (F,) float IoU per frame between the projected truth mesh and the mask
    (NaN where both are empty, :mod:`reports.metrics`)."""
    import cv2

    seq_dir = Path(seq_dir)
    rig = load_calib(seq_dir / "calib.json")
    meshes = sorted((seq_dir / "truth" / "meshes").glob("*.ply"))
    if not meshes:
        raise InputError(f"{seq_dir}: no truth/meshes/*.ply (not a synthetic sequence?)")
    ious = {name: np.zeros(len(meshes)) for name in rig.names}
    for k, ply in enumerate(meshes):
        mesh = read_ply(ply)
        for name, cam in rig.cameras.items():
            png = seq_dir / name / "masks" / f"{ply.stem}.png"
            mask = cv2.imread(str(png), cv2.IMREAD_GRAYSCALE)
            if mask is None:
                raise InputError(f"{png}: missing or unreadable mask")
            in_front = cam.to_cam(mesh.vertices)[:, 2] > 1e-3
            faces = mesh.faces[np.all(in_front[mesh.faces], axis=1)]
            projected = rasterize_triangles(_project_cv2(mesh.vertices, cam)[faces], cam.image_size)
            ious[name][k] = iou(projected, mask > 0)
    return ious
