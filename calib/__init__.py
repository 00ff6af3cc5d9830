"""Cameras, real and virtual: the camera model, calib.json, importers and ChArUco calibration.

Importing this package imports numpy only (no bpy, open3d, torch).
"""

from calib.camera import Camera
from calib.errors import CalibError, InputError
from calib.io import Rig, load_calib, save_calib
from calib.plane import Plane

__all__ = ["Camera", "CalibError", "InputError", "Plane", "Rig", "load_calib", "save_calib"]
