"""COLMAP sparse models (``cameras.bin|txt`` + ``images.bin|txt``) through pycolmap.

Every registered image becomes one camera named after its file's stem
(``cam03/000120.jpg`` -> ``000120``; when stems collide, the path without its suffix
with ``/`` -> ``_``, e.g. ``cam03_000120``).

COLMAP puts the centre of the top-left pixel at (0.5, 0.5); :mod:`calib.camera` puts it
at (0, 0), so the principal point is shifted by -0.5. COLMAP's world frame is whatever
the reconstruction chose (not necessarily metres or Z up), so the floor is left unknown.
"""

from __future__ import annotations

from pathlib import PurePosixPath

import numpy as np

from calib.camera import Camera
from calib.errors import CalibError
from calib.importers.common import check_source
from calib.io import Rig

# COLMAP model -> (fx, fy, cx, cy, OpenCV distortion) from its parameter vector.
_MODELS = {
    "SIMPLE_PINHOLE": lambda p: (p[0], p[0], p[1], p[2], []),
    "PINHOLE": lambda p: (p[0], p[1], p[2], p[3], []),
    "SIMPLE_RADIAL": lambda p: (p[0], p[0], p[1], p[2], [p[3], 0, 0, 0]),
    "RADIAL": lambda p: (p[0], p[0], p[1], p[2], [p[3], p[4], 0, 0]),
    "OPENCV": lambda p: (p[0], p[1], p[2], p[3], list(p[4:8])),
    "FULL_OPENCV": lambda p: (p[0], p[1], p[2], p[3], list(p[4:12])),
}
SUPPORTED_MODELS = tuple(_MODELS)
COLMAP_PIXEL_OFFSET = 0.5


def intrinsics_from_colmap(model: str, params, where: str):
    """COLMAP camera model name and params -> ((3, 3) K in our pixel convention, (D,) dist)."""
    if model not in _MODELS:
        raise CalibError(f"{where}: camera model {model} is not supported "
                         f"(supported: {', '.join(SUPPORTED_MODELS)}); undistort the model first")
    fx, fy, cx, cy, dist = _MODELS[model](np.asarray(params, float))
    K = np.array([[fx, 0, cx - COLMAP_PIXEL_OFFSET], [0, fy, cy - COLMAP_PIXEL_OFFSET], [0, 0, 1]])
    dist = np.array(dist, float)
    if dist.size == 4:
        dist = np.r_[dist, 0.0]
    return K, dist


def _read_reconstruction(model_dir):
    import pycolmap

    model_dir = check_source(model_dir, "COLMAP model folder")
    for stem in ("cameras", "images"):
        if not any((model_dir / f"{stem}.{ext}").is_file() for ext in ("bin", "txt")):
            raise CalibError(f"{model_dir}: not a COLMAP model (no {stem}.bin or {stem}.txt)")
    try:
        return model_dir, pycolmap.Reconstruction(str(model_dir))
    except Exception as e:  # pycolmap raises plain RuntimeError/ValueError on bad files
        raise CalibError(f"{model_dir}: cannot read the COLMAP model ({str(e).splitlines()[0]})") from None


def _camera_names(image_names: list[str]) -> list[str]:
    stems = [PurePosixPath(n).stem for n in image_names]
    if len(set(stems)) == len(stems):
        return stems
    return [str(PurePosixPath(n).with_suffix("")).replace("/", "_") for n in image_names]


def load_colmap(model_dir) -> Rig:
    """Read a COLMAP sparse model folder into a :class:`calib.Rig` (registered images only)."""
    model_dir, rec = _read_reconstruction(model_dir)
    images = sorted((im for im in rec.images.values() if im.has_pose), key=lambda im: im.name)
    if not images:
        raise CalibError(f"{model_dir}: the COLMAP model has no registered images")
    cameras: dict[str, Camera] = {}
    for name, im in zip(_camera_names([im.name for im in images]), images):
        col = rec.cameras[im.camera_id]
        where = f"{model_dir}: image {im.name!r}"
        K, dist = intrinsics_from_colmap(col.model.name, col.params, where)
        pose = im.cam_from_world()
        try:
            cameras[name] = Camera(K=K, R=pose.rotation.matrix(), t=pose.translation, dist=dist,
                                   image_size=(col.width, col.height), name=name)
        except CalibError as e:
            raise CalibError(f"{where}: {e}") from None
    return Rig(cameras)
