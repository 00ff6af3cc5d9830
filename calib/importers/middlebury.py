"""Middlebury multi-view ``*_par.txt`` files (Seitz et al.): P = K [R | t] per image.

Layout: the first line is the number of images; then one line per image::

    imgname.png k11 k12 k13 k21 k22 k23 k31 k32 k33 r11 r12 r13 r21 r22 r23 r31 r32 r33 t1 t2 t3

``R, t`` are ``cam_from_world`` and the image origin is the top-left pixel, as in
:mod:`calib.camera`; the values are taken as they are (no distortion). Cameras are
named after the image file's stem (``dinoSR0001.png`` -> ``dinoSR0001``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from calib.camera import Camera
from calib.errors import CalibError
from calib.importers.common import check_source, image_size_of, nearest_rotation, parse_image_size
from calib.io import Rig

N_FIELDS = 22  # name + 9 K + 9 R + 3 t


def _parse_line(line: str, where: str):
    parts = line.split()
    if len(parts) != N_FIELDS:
        raise CalibError(f"{where}: expected {N_FIELDS} fields (name, K, R, t), found {len(parts)}")
    try:
        values = np.array([float(v) for v in parts[1:]])
    except ValueError as e:
        raise CalibError(f"{where}: {e}") from None
    if not np.all(np.isfinite(values)):
        raise CalibError(f"{where}: contains NaN or infinity")
    return parts[0], values[:9].reshape(3, 3), values[9:18].reshape(3, 3), values[18:]


def _size_for(image: Path, image_size, where: str) -> tuple[int, int]:
    if image_size is not None:
        return image_size
    if not image.is_file():
        raise CalibError(f"{where}: image {image.name} is not beside the file; pass the image size")
    return image_size_of(image)


def load_middlebury_par(path, image_size=None) -> Rig:
    """Read a Middlebury ``*_par.txt`` into a :class:`calib.Rig` (floor unknown).

    Args:
        path: the ``*_par.txt`` file.
        image_size: (W, H) for every camera; by default read from each image beside the file.
    """
    path = check_source(path, "Middlebury parameter file")
    size = parse_image_size(image_size, str(path))
    lines = [ln for ln in path.read_text().splitlines() if ln.strip()]
    if not lines:
        raise CalibError(f"{path}: empty file")
    try:
        count = int(lines[0].split()[0])
    except ValueError:
        raise CalibError(f"{path}: line 1 must be the number of images, got {lines[0][:40]!r}") from None
    if count != len(lines) - 1:
        raise CalibError(f"{path}: line 1 says {count} images but {len(lines) - 1} follow")
    cameras: dict[str, Camera] = {}
    for i, line in enumerate(lines[1:], start=2):
        where = f"{path}: line {i}"
        image, K, R, t = _parse_line(line, where)
        name = Path(image).stem
        if name in cameras:
            raise CalibError(f"{where}: image {image} is listed twice")
        K = K / K[2, 2] if K[2, 2] != 0 else K
        R = nearest_rotation(R, f"{where} (camera {name!r})")
        try:
            cameras[name] = Camera(K=K, R=R, t=t, dist=np.zeros(5), name=name,
                                   image_size=_size_for(path.parent / image, size, where))
        except CalibError as e:
            raise CalibError(f"{where}: {e}") from None
    return Rig(cameras)
