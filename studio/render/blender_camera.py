"""The project's one OpenCV-to-Blender camera conversion (conventions: calib/camera.py).

A Blender camera looks down its local -Z with +Y up, so its object matrix is the
OpenCV ``world_from_cam`` with the camera's Y and Z axes flipped. The intrinsics map
as follows (sensor fit HORIZONTAL, so every length is measured along the image width):

- ``lens / sensor_width = fx / W``;
- non-square pixels: ``fy / fx = pixel_aspect_x / pixel_aspect_y`` (Blender wants
  both aspects >= 1, so the smaller one is 1);
- principal point: ``shift_x = 0.5 - (cx + 0.5) / W`` and
  ``shift_y = (cy + 0.5 - H / 2) * pixel_aspect_y / (pixel_aspect_x * W)``
  (shifts are fractions of the width; ``+ 0.5`` converts OpenCV's pixel-centre
  origin to Blender's pixel-edge origin; Blender's y runs up, rows run down).

Cycles renders the *ideal* (undistorted) image: Blender has no OpenCV distortion.
A camera with distortion is rendered without it; :func:`distort_render` warps such a
render into the real camera's distorted image.
"""

from __future__ import annotations

import numpy as np

from calib.camera import Camera
from calib.errors import InputError

SENSOR_WIDTH_MM = 36.0
_FLIP_YZ = np.diag([1.0, -1.0, -1.0, 1.0])


def blender_intrinsics(camera: Camera, sensor_width: float = SENSOR_WIDTH_MM) -> dict:
    """The Blender camera and render settings that reproduce ``camera.K`` and image size.

    Returns a dict with ``lens``, ``sensor_width``, ``sensor_height``, ``shift_x``,
    ``shift_y``, ``pixel_aspect_x``, ``pixel_aspect_y``, ``resolution_x``, ``resolution_y``.
    Raises InputError for a skewed K (Blender cannot represent skew).
    """
    K = camera.K
    w, h = camera.image_size
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    if abs(K[0, 1]) > 1e-9 * fx:
        raise InputError(f"camera {camera.name!r}: K has skew {K[0, 1]:g}; Blender cannot render skewed pixels")
    ratio = fy / fx  # = aspect_x / aspect_y
    ax, ay = (ratio, 1.0) if ratio >= 1 else (1.0, 1.0 / ratio)
    return {
        "lens": fx * sensor_width / w,
        "sensor_width": sensor_width,
        "sensor_height": sensor_width * (h * ay) / (w * ax),
        "shift_x": 0.5 - (cx + 0.5) / w,
        "shift_y": (cy + 0.5 - 0.5 * h) * ay / (ax * w),
        "pixel_aspect_x": ax,
        "pixel_aspect_y": ay,
        "resolution_x": w,
        "resolution_y": h,
    }


def blender_matrix_world(camera: Camera) -> np.ndarray:
    """(4, 4) float: the Blender camera object's ``matrix_world`` (world from Blender camera)."""
    return camera.world_from_cam @ _FLIP_YZ


def apply_camera(cam_obj, scene, camera: Camera, *, clip_start: float = 0.01,
                 clip_end: float = 1000.0) -> None:
    """Make the Blender camera object ``cam_obj`` and ``scene``'s render size match ``camera``.

    Sets the object's world matrix (it must have no parent), its perspective lens, sensor
    (fit HORIZONTAL) and shift, the scene's resolution at 100 % and pixel aspect, and
    makes ``cam_obj`` the scene's camera. Distortion is not rendered (see module doc).
    """
    from mathutils import Matrix

    if cam_obj.type != "CAMERA":
        raise InputError(f"apply_camera: object {cam_obj.name!r} is a {cam_obj.type}, not a CAMERA")
    p = blender_intrinsics(camera)
    cam_obj.parent = None
    cam_obj.matrix_world = Matrix(blender_matrix_world(camera).tolist())
    data = cam_obj.data
    data.type = "PERSP"
    data.sensor_fit = "HORIZONTAL"
    data.lens_unit = "MILLIMETERS"
    for key in ("lens", "sensor_width", "sensor_height", "shift_x", "shift_y"):
        setattr(data, key, p[key])
    data.clip_start, data.clip_end = clip_start, clip_end
    r = scene.render
    r.resolution_x, r.resolution_y = p["resolution_x"], p["resolution_y"]
    r.resolution_percentage = 100
    r.pixel_aspect_x, r.pixel_aspect_y = p["pixel_aspect_x"], p["pixel_aspect_y"]
    r.use_border = False
    scene.camera = cam_obj


def camera_from_blender(cam_obj, scene, name: str | None = None) -> Camera:
    """The inverse of :func:`apply_camera`: a distortion-free Camera from Blender settings.

    Handles any sensor fit (AUTO, HORIZONTAL, VERTICAL) and resolution percentage, so an
    artist's camera can be brought back into calib.
    """
    r = scene.render
    pct = r.resolution_percentage / 100.0
    w, h = round(r.resolution_x * pct), round(r.resolution_y * pct)
    ax, ay = r.pixel_aspect_x, r.pixel_aspect_y
    d = cam_obj.data
    fit = d.sensor_fit
    if fit == "AUTO":
        fit = "HORIZONTAL" if w * ax >= h * ay else "VERTICAL"
    # the fit dimension's size in x-pixel units, and its sensor length (AUTO: always the width)
    fit_px = w if fit == "HORIZONTAL" else h * ay / ax
    sensor = d.sensor_height if d.sensor_fit == "VERTICAL" else d.sensor_width
    fx = d.lens / sensor * fit_px
    fy = fx * ax / ay
    cx = 0.5 * w - d.shift_x * fit_px - 0.5
    cy = 0.5 * h + d.shift_y * fit_px * ax / ay - 0.5
    M = np.array(cam_obj.matrix_world, float) @ _FLIP_YZ  # world_from_cam (OpenCV)
    Rw = M[:3, :3]
    scale = np.linalg.norm(Rw, axis=0)
    Rw = Rw / scale
    R = Rw.T
    t = -R @ M[:3, 3]
    K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]
    return Camera(K=K, R=R, t=t, image_size=(w, h), name=name or cam_obj.name)


def distort_render(image, camera: Camera, interpolation=None) -> np.ndarray:
    """(H, W[, C]) ideal render of ``camera`` -> (H, W[, C]) image with ``camera.dist`` applied.

    For every pixel of the distorted image, sample the ideal image at its undistorted
    position (``cv2.remap``, bilinear by default). Without distortion, a copy.
    """
    import cv2

    img = np.asarray(image)
    if not camera.has_distortion:
        return img.copy()
    w, h = camera.image_size
    u, v = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))
    ideal = camera.undistort_pixels(np.stack([u.ravel(), v.ravel()], axis=1))
    mx = ideal[:, 0].reshape(h, w).astype(np.float32)
    my = ideal[:, 1].reshape(h, w).astype(np.float32)
    interp = cv2.INTER_LINEAR if interpolation is None else interpolation
    return cv2.remap(img, mx, my, interp, borderMode=cv2.BORDER_CONSTANT)
