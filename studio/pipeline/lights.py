"""The default key light of a sequence, when the user gives none."""

from __future__ import annotations

import numpy as np

from calib.camera import Camera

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
