"""OpenCV ``FileStorage`` calibrations in the EasyMocap layout: ``intri.yml`` + ``extri.yml``.

``intri.yml``: ``names`` (a sequence of camera names), then per camera ``K_<cam>`` (3x3)
and ``dist_<cam>`` (1x4, 1x5, 1x8 ...; optional), and optionally ``H_<cam>`` / ``W_<cam>``
(image height and width). ``extri.yml``: per camera ``Rot_<cam>`` (3x3 rotation) or
``R_<cam>`` (a 3x1 Rodrigues vector, or a 3x3 matrix), and ``T_<cam>`` (3x1 translation,
metres), both ``cam_from_world`` as in :mod:`calib.camera`. OpenCV's pixel convention is
ours, so K is taken as it is.
"""

from __future__ import annotations

import numpy as np

from calib.camera import Camera
from calib.errors import CalibError
from calib.importers.common import check_source, nearest_rotation, parse_image_size
from calib.io import Rig


def _cv2_reason(err: BaseException) -> str:
    """The useful tail of an OpenCV error message, e.g. "x.yml(3): Missing , between the elements"."""
    text = " ".join(str(err).split())
    return text.split(" in function ")[-1].strip("'") if " in function " in text else text[:160]


class _Storage:
    """A read-only cv2.FileStorage whose missing keys are one-line errors naming the file."""

    def __init__(self, path):
        import cv2

        self.path = check_source(path, "OpenCV calibration file")
        try:
            self.fs = cv2.FileStorage(str(self.path), cv2.FILE_STORAGE_READ)
        except (cv2.error, SystemError) as e:  # parser errors may come wrapped in a SystemError
            raise CalibError(f"{self.path}: not a readable OpenCV FileStorage file "
                             f"({_cv2_reason(e.__cause__ or e)})") from None
        if not self.fs.isOpened():
            raise CalibError(f"{self.path}: cannot open it as an OpenCV FileStorage file")

    def has(self, key: str) -> bool:
        node = self.fs.getNode(key)
        return not (node.empty() or node.isNone())

    def matrix(self, key: str, required: bool = True):
        if not self.has(key):
            if required:
                raise CalibError(f"{self.path}: missing the key {key!r}")
            return None
        mat = self.fs.getNode(key).mat()
        if mat is None:
            raise CalibError(f"{self.path}: {key!r} is not a matrix")
        mat = np.asarray(mat, float)
        if not np.all(np.isfinite(mat)):
            raise CalibError(f"{self.path}: {key!r} contains NaN or infinity")
        return mat

    def number(self, key: str):
        return int(round(self.fs.getNode(key).real())) if self.has(key) else None

    def names(self) -> list[str]:
        node = self.fs.getNode("names")
        if node.empty() or node.isNone() or not node.isSeq() or node.size() == 0:
            raise CalibError(f"{self.path}: missing the camera list 'names'")
        return [node.at(i).string() for i in range(node.size())]


def _rotation(extri: _Storage, name: str) -> np.ndarray:
    import cv2

    where = f"{extri.path}: camera {name!r}"
    R = extri.matrix(f"Rot_{name}", required=False)
    if R is None:
        R = extri.matrix(f"R_{name}")
        if R.size == 3:
            R = cv2.Rodrigues(R.reshape(3, 1))[0]
    if R.shape != (3, 3):
        raise CalibError(f"{where} field 'R': shape {R.shape}, expected 3x3 or a 3x1 Rodrigues vector")
    return nearest_rotation(R, f"{where} field 'R'")


def _image_size(intri: _Storage, name: str, image_size):
    if image_size is not None:
        return image_size
    w, h = intri.number(f"W_{name}"), intri.number(f"H_{name}")
    if w is None or h is None:
        raise CalibError(f"{intri.path}: camera {name!r} has no W_{name}/H_{name}; pass the image size")
    return parse_image_size((w, h), f"{intri.path}: camera {name!r}")


def load_opencv_yml(intri, extri, image_size=None) -> Rig:
    """Read EasyMocap-style ``intri.yml`` and ``extri.yml`` into a :class:`calib.Rig`.

    Args:
        intri, extri: the two FileStorage files (YAML, XML or JSON, as OpenCV reads them).
        image_size: (W, H) for every camera; by default ``W_<cam>``/``H_<cam>`` from intri.
    """
    fi, fe = _Storage(intri), _Storage(extri)
    size = parse_image_size(image_size, str(fi.path))
    cameras: dict[str, Camera] = {}
    for name in fi.names():
        K = fi.matrix(f"K_{name}")
        dist = fi.matrix(f"dist_{name}", required=False)
        T = fe.matrix(f"T_{name}")
        try:
            cameras[name] = Camera(K=K, R=_rotation(fe, name), t=T.reshape(-1),
                                   dist=np.zeros(5) if dist is None else dist.reshape(-1),
                                   image_size=_image_size(fi, name, size), name=name)
        except CalibError as e:
            msg = str(e)
            raise CalibError(msg if msg.startswith(str(fi.path)) or msg.startswith(str(fe.path))
                             else f"{fi.path}: {msg}") from None
    return Rig(cameras)
