"""Lights from the command line (``--lights``), and the default key light when the user gives none."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from calib.camera import Camera
from calib.errors import InputError
from studio.render.lights import LightSpec, load_lights

DEFAULT_DISTANCE = 3.0   # metres from the subject's floor point, horizontally
DEFAULT_HEIGHT = 2.6     # metres above the floor
DEFAULT_ANGLE = 60.0     # degrees between the camera's and the light's azimuth around the subject


def default_light(g, camera: Camera, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """(3,) float, world: a key light beside the camera, so the shadow falls across the scene.

    ``g`` (3,) world is the subject's floor point. The light sits ``DEFAULT_ANGLE`` degrees
    round from the camera's azimuth (paper App. C ranges: 2-5 m out, 1.75-3.5 m high).
    """
    g, up = np.asarray(g, float), np.asarray(up, float)
    to_cam = camera.center - g
    to_cam -= (to_cam @ up) * up
    to_cam /= np.linalg.norm(to_cam)
    side = np.cross(up, to_cam)
    a = np.radians(DEFAULT_ANGLE)
    horizontal = np.cos(a) * to_cam + np.sin(a) * side
    return g + DEFAULT_DISTANCE * horizontal + DEFAULT_HEIGHT * up


def light_names(k: int) -> list[str]:
    """The names of ``k`` lights given by position only: ``key`` for one, ``light00``, ... for more."""
    return ["key"] if k == 1 else [f"light{i:02d}" for i in range(k)]


def parse_lights(values, radius: float = 0.0, kind: str = "point") -> list[LightSpec] | None:
    """``--lights``: x y z triples (the calibration's frame and unit) or one lights.json path.

    ``values`` is the list of strings from the command line (or None: no lights given).
    Triples get ``radius`` and ``kind``; a lights.json file says its own (:mod:`studio.render.lights`).
    The commands also run it as the ``--lights`` check when the arguments are parsed.
    """
    if not values:
        return None
    values = [str(v) for v in values]
    if len(values) == 1 and not _is_number(values[0]):
        return load_lights(Path(values[0]))
    bad = [v for v in values if not _is_number(v)]
    if bad:
        raise InputError(f"--lights: expected x y z numbers or one lights.json file, got {bad[0]!r}")
    odd = [v for v in values if not np.isfinite(float(v))]
    if odd:
        raise InputError(f"--lights: {odd[0]!r} is not a finite number (a light needs a position x y z)")
    if len(values) % 3:
        raise InputError(f"--lights: needs x y z triples, got {len(values)} numbers")
    xyz = np.asarray([float(v) for v in values]).reshape(-1, 3)
    return [LightSpec(position=tuple(p), name=n, kind=kind, radius=radius)
            for p, n in zip(xyz, light_names(len(xyz)))]


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
