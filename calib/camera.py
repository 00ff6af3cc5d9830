"""The camera model: one immutable OpenCV pinhole camera with distortion.

Conventions (stated here once; every other module refers to this docstring):

- Units are metres. The world frame is right-handed with **Z up**; the floor is
  the plane z = 0 unless a calib.json ``floor`` entry says otherwise
  (:class:`calib.plane.Plane`).
- ``cam_from_world`` maps world points into the camera frame:
  ``x_cam = R @ x_world + t``. The camera frame is OpenCV's: x right, y down,
  z forward (the optical axis). The camera centre is ``C = -R.T @ t``.
- Pixels are ``(u, v)`` = (column, row); pixel (0, 0) is the *centre* of the
  top-left pixel, so the image spans u in [-0.5, W - 0.5].
- ``K = [[fx, s, cx], [0, fy, cy], [0, 0, 1]]`` (skew ``s`` is allowed, usually 0).
- Distortion is OpenCV's vector ``(k1, k2, p1, p2[, k3[, k4, k5, k6]])``,
  applied to normalised coordinates ``(x/z, y/z)`` before K.
- "Ideal" pixels are undistorted pixels: ``K @ (x/z, y/z, 1)``.
- Blender's camera looks down -Z with +Y up; that conversion lives only in
  ``studio.render`` (flip the camera's Y and Z axes), nowhere else.

Array arguments document their shape and frame, e.g. ``(N, 3) float, world``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from calib.errors import CalibError
from calib.plane import Plane

ORTHO_TOL = 1e-5  # max |R R^T - I| of a rotation in calib.json (R to 6 decimals meets it)


def _frozen(a, shape, name: str, camera: str) -> np.ndarray:
    arr = np.array(a, dtype=np.float64)
    if shape is not None and arr.shape != shape:
        raise CalibError(f"camera {camera!r}: {name} has shape {arr.shape}, expected {shape}")
    if not np.all(np.isfinite(arr)):
        raise CalibError(f"camera {camera!r}: {name} contains NaN or infinity")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Camera:
    """An immutable calibrated camera (see the module docstring for conventions).

    Attributes:
        K: (3, 3) float, intrinsics (pixels).
        dist: (D,) float, OpenCV distortion, D in {0, 4, 5, 8}.
        R: (3, 3) float, rotation of ``cam_from_world``.
        t: (3,) float, translation of ``cam_from_world`` (metres).
        image_size: (width, height) in pixels.
        name: the camera's id in calib.json.
    """

    K: np.ndarray
    R: np.ndarray
    t: np.ndarray
    image_size: tuple[int, int]
    dist: np.ndarray = field(default_factory=lambda: np.zeros(5))
    name: str = "cam"

    def __post_init__(self):
        n = self.name
        set_ = object.__setattr__
        set_(self, "K", _frozen(self.K, (3, 3), "K", n))
        set_(self, "R", _frozen(self.R, (3, 3), "R", n))
        set_(self, "t", _frozen(np.ravel(self.t), (3,), "t", n))
        dist = _frozen(np.ravel(self.dist), None, "dist", n)
        if dist.size not in (0, 4, 5, 8, 12, 14):
            raise CalibError(f"camera {n!r}: dist has {dist.size} coefficients, expected 4, 5, 8, 12 or 14")
        if dist.size == 14 and np.any(dist[12:] != 0):
            raise CalibError(f"camera {n!r}: dist has a tilted-sensor model (tauX, tauY), which is not supported")
        set_(self, "dist", dist)
        K = self.K
        if K[0, 0] <= 0 or K[1, 1] <= 0:
            raise CalibError(f"camera {n!r}: K has a non-positive focal length (fx={K[0, 0]:g}, fy={K[1, 1]:g})")
        if abs(K[1, 0]) + abs(K[2, 0]) + abs(K[2, 1]) > 1e-9 or abs(K[2, 2] - 1) > 1e-9:
            raise CalibError(f"camera {n!r}: K must be upper-triangular with K[2,2] = 1")
        R = self.R
        err = np.abs(R @ R.T - np.eye(3)).max()
        if err > ORTHO_TOL:
            raise CalibError(f"camera {n!r}: R is not orthonormal (max |R R^T - I| = {err:.2g}, more than the "
                             f"tolerance {ORTHO_TOL:g}; write R with at least 6 decimals)")
        if np.linalg.det(R) < 0:
            raise CalibError(f"camera {n!r}: R has det -1 (a reflection, not a rotation)")
        w, h = (int(v) for v in self.image_size)
        if w <= 0 or h <= 0 or (w, h) != tuple(self.image_size):
            raise CalibError(f"camera {n!r}: image_size must be two positive integers, got {self.image_size}")
        set_(self, "image_size", (w, h))

    # ----- constructors -------------------------------------------------
    @classmethod
    def look_at(cls, center, target, up=(0.0, 0.0, 1.0), *, K=None, fov_deg: float = 50.0,
                image_size=(640, 480), dist=None, name: str = "cam") -> "Camera":
        """A camera at ``center`` (3,) world looking at ``target`` (3,) world.

        The image's rows run down along -``up`` projected on the image plane.
        Without ``K``, square pixels and a horizontal field of view ``fov_deg``
        with the principal point at the image centre.
        """
        center = np.asarray(center, float)
        z = np.asarray(target, float) - center
        z /= np.linalg.norm(z)
        up = np.asarray(up, float)
        x = np.cross(z, up)
        if np.linalg.norm(x) < 1e-8:  # looking along up: any perpendicular will do
            x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        R = np.stack([x, y, z])
        if K is None:
            w, h = image_size
            f = 0.5 * w / np.tan(np.radians(fov_deg) / 2)
            K = [[f, 0, (w - 1) / 2], [0, f, (h - 1) / 2], [0, 0, 1]]
        return cls(K=K, R=R, t=-R @ center, image_size=tuple(image_size),
                   dist=np.zeros(5) if dist is None else dist, name=name)

    def replace(self, **changes) -> "Camera":
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def scaled(self, factor: float) -> "Camera":
        """The same camera at an image ``factor`` times larger (pixel-centre convention kept)."""
        S = np.diag([factor, factor, 1.0])
        K = S @ self.K
        K[0, 2] = (self.K[0, 2] + 0.5) * factor - 0.5
        K[1, 2] = (self.K[1, 2] + 0.5) * factor - 0.5
        w, h = self.image_size
        return self.replace(K=K, image_size=(round(w * factor), round(h * factor)))

    # ----- derived quantities -------------------------------------------
    @property
    def width(self) -> int:
        return self.image_size[0]

    @property
    def height(self) -> int:
        return self.image_size[1]

    @property
    def center(self) -> np.ndarray:
        """(3,) float, world: the camera centre C = -R^T t."""
        return -self.R.T @ self.t

    @property
    def cam_from_world(self) -> np.ndarray:
        """(4, 4) float: homogeneous world-to-camera transform."""
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = self.R, self.t
        return T

    @property
    def world_from_cam(self) -> np.ndarray:
        """(4, 4) float: homogeneous camera-to-world transform."""
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = self.R.T, self.center
        return T

    @property
    def forward(self) -> np.ndarray:
        """(3,) float, world: the optical axis (camera +z)."""
        return self.R[2].copy()

    @property
    def has_distortion(self) -> bool:
        return bool(np.any(self.dist != 0))

    # ----- projection ----------------------------------------------------
    def to_cam(self, points_world) -> np.ndarray:
        """(N, 3) world -> (N, 3) camera frame."""
        p = np.asarray(points_world, float).reshape(-1, 3)
        return p @ self.R.T + self.t

    def distort_normalized(self, xy) -> np.ndarray:
        """(N, 2) ideal normalised coords -> (N, 2) distorted normalised coords (OpenCV model)."""
        xy = np.asarray(xy, float).reshape(-1, 2)
        d = np.zeros(14)
        d[: self.dist.size] = self.dist
        k1, k2, p1, p2, k3, k4, k5, k6, s1, s2, s3, s4 = d[:12]
        x, y = xy[:, 0], xy[:, 1]
        r2 = x * x + y * y
        radial = (1 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1 + r2 * (k4 + r2 * (k5 + r2 * k6)))
        xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x) + s1 * r2 + s2 * r2 * r2
        yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y + s3 * r2 + s4 * r2 * r2
        return np.stack([xd, yd], axis=1)

    def _apply_K(self, xy) -> np.ndarray:
        K = self.K
        u = K[0, 0] * xy[:, 0] + K[0, 1] * xy[:, 1] + K[0, 2]
        v = K[1, 1] * xy[:, 1] + K[1, 2]
        return np.stack([u, v], axis=1)

    def _remove_K(self, px) -> np.ndarray:
        """(N, 2) ideal pixels -> (N, 2) normalised coords: K^-1 in closed form (K is upper triangular)."""
        K = self.K
        y = (px[:, 1] - K[1, 2]) / K[1, 1]
        x = (px[:, 0] - K[0, 2] - K[0, 1] * y) / K[0, 0]
        return np.stack([x, y], axis=1)

    def project(self, points_world, distort: bool = True) -> np.ndarray:
        """(N, 3) world -> (N, 2) pixels. Points behind the camera get NaN."""
        uv, _ = self.project_with_depth(points_world, distort)
        return uv

    def project_with_depth(self, points_world, distort: bool = True):
        """(N, 3) world -> ((N, 2) pixels, (N,) depth z_cam). Points with z <= 0 get NaN pixels."""
        pc = self.to_cam(points_world)
        z = pc[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            xy = pc[:, :2] / z[:, None]
        xy[z <= 1e-12] = np.nan
        if distort and self.has_distortion:
            xy = self.distort_normalized(xy)
        return self._apply_K(xy), z

    def undistort_points(self, pixels) -> np.ndarray:
        """(N, 2) distorted pixels -> (N, 2) ideal normalised coords (x/z, y/z), via OpenCV."""
        px = np.asarray(pixels, float).reshape(-1, 2)
        if not self.has_distortion:
            return self._remove_K(px)
        import cv2

        crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-12)
        out = cv2.undistortPointsIter(px.reshape(-1, 1, 2), self.K, self.dist, None, None, crit)
        return out.reshape(-1, 2)

    def undistort_pixels(self, pixels) -> np.ndarray:
        """(N, 2) distorted pixels -> (N, 2) ideal pixels (same K, no distortion)."""
        return self._apply_K(self.undistort_points(pixels))

    def distort_pixels(self, ideal_pixels) -> np.ndarray:
        """(N, 2) ideal pixels -> (N, 2) distorted pixels."""
        px = np.asarray(ideal_pixels, float).reshape(-1, 2)
        return self._apply_K(self.distort_normalized(self._remove_K(px)))

    def rays(self, pixels) -> np.ndarray:
        """(N, 2) pixels -> (N, 3) unit ray directions, world. Every ray starts at ``center``."""
        xy = self.undistort_points(pixels)
        d_cam = np.c_[xy, np.ones(len(xy))]
        d = d_cam @ self.R  # R^T @ d for each row
        return d / np.linalg.norm(d, axis=1, keepdims=True)

    def unproject(self, pixels, depth) -> np.ndarray:
        """(N, 2) pixels and (N,) or scalar depth z_cam -> (N, 3) world points."""
        xy = self.undistort_points(pixels)
        z = np.broadcast_to(np.asarray(depth, float), (len(xy),))
        pc = np.c_[xy * z[:, None], z]
        return (pc - self.t) @ self.R

    def intersect_plane(self, pixels, plane) -> np.ndarray:
        """(N, 2) pixels -> (N, 3) world points where their rays meet ``plane``.

        Rays parallel to the plane or meeting it behind the camera give NaN.
        """
        d = self.rays(pixels)
        return plane.intersect_rays(self.center, d)

    def intersect_floor(self, pixels, floor=None) -> np.ndarray:
        """(N, 2) pixels -> (N, 3) world points on the floor (z = 0 by default)."""
        return self.intersect_plane(pixels, floor or Plane.floor())

    # ----- images ----------------------------------------------------------
    def undistort_image(self, image, interpolation=None) -> np.ndarray:
        """(H, W[, C]) image -> the same image as this camera without distortion (same K)."""
        import cv2

        if not self.has_distortion:
            return np.asarray(image).copy()
        interp = cv2.INTER_NEAREST if interpolation is None else interpolation
        mx, my = cv2.initUndistortRectifyMap(self.K, self.dist, None, self.K, self.image_size, cv2.CV_32FC1)
        return cv2.remap(np.asarray(image), mx, my, interp)

    def in_image(self, pixels, margin: float = 0.0) -> np.ndarray:
        """(N, 2) pixels -> (N,) bool: inside the image (pixel-centre convention)."""
        uv = np.asarray(pixels, float).reshape(-1, 2)
        w, h = self.image_size
        with np.errstate(invalid="ignore"):
            return ((uv[:, 0] >= -0.5 - margin) & (uv[:, 0] < w - 0.5 + margin)
                    & (uv[:, 1] >= -0.5 - margin) & (uv[:, 1] < h - 0.5 + margin))

    def __repr__(self) -> str:
        c = self.center
        return (f"Camera({self.name!r}, {self.width}x{self.height}, fx={self.K[0, 0]:.1f}, "
                f"fy={self.K[1, 1]:.1f}, C=({c[0]:.3f}, {c[1]:.3f}, {c[2]:.3f}))")
