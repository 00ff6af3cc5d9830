"""Similarity transforms between a user's calibration frame and the internal world.

A calibration may come in any rigid frame and unit (camera 0 as the origin, millimetres,
Y up, a tilted floor). Every stage of ``studio process`` works in one *internal world*
instead: metres, Z up, the floor at z = 0 (the conventions of :mod:`calib.camera`). The
map between the two is one similarity, built once when the scene is set up::

    x_internal = scale * rotation @ x_user + translation

``scale`` is metres per user unit. Outputs meant for the user (meshes, g, lights) are
mapped back with :meth:`Similarity.inverse`; images and IoUs do not depend on the frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from calib.camera import Camera
from calib.errors import CalibError
from calib.plane import Plane

UNITS = {"m": 1.0, "dm": 0.1, "cm": 0.01, "mm": 0.001}
PLAUSIBLE_HEIGHT = (0.3, 3.0)  # metres: a subject outside this is most likely a unit error


def metres_per_unit(units: str, where: str = "calib.json") -> float:
    """The scale of a length unit name (``m``, ``dm``, ``cm``, ``mm``) in metres."""
    try:
        return UNITS[units]
    except (KeyError, TypeError):
        raise CalibError(f"{where}: units must be one of {', '.join(UNITS)}, got {units!r}") from None


def unit_fix(height_m: float, units: str) -> str | None:
    """The unit that makes a subject ``height_m`` metres tall (measured with lengths in ``units``)
    plausible, i.e. within PLAUSIBLE_HEIGHT (the nearest to a person's 1.7 m); None if it already is,
    or if no unit of :data:`UNITS` makes it so (a scale error rather than a unit error)."""
    lo, hi = PLAUSIBLE_HEIGHT
    if lo <= height_m <= hi or not np.isfinite(height_m) or height_m <= 0:
        return None
    fits = {u: height_m * m / UNITS[units] for u, m in UNITS.items() if lo <= height_m * m / UNITS[units] <= hi}
    return min(fits, key=lambda u: abs(np.log(fits[u] / 1.7)), default=None)


def height_hint(height_m: float, units: str, where: str, fix: str, otherwise: str = "") -> str | None:
    """One line for a subject ``height_m`` metres tall outside PLAUSIBLE_HEIGHT (None when it is within),
    ``where`` naming it (e.g. "the subject (coarse hull of frame 0)"): the unit (of :data:`UNITS`) that
    would make it plausible and ``fix``, what to do (formatted with ``unit``, e.g. "pass --units
    {unit}"); when no unit does, the factor that would give a person's 1.7 m and ``otherwise``.
    """
    lo, hi = PLAUSIBLE_HEIGHT
    if lo <= height_m <= hi:
        return None
    head = f"{where} is {height_m:.4g} m tall, outside the plausible {lo:g}-{hi:g} m"
    unit = unit_fix(height_m, units)
    if unit is None:
        return f"{head}: check the scale of the lengths (x {1.7 / height_m:.3g} would give 1.7 m)" + (
            f"; {otherwise}" if otherwise else "")
    factor = UNITS[unit] / UNITS[units]
    return (f"{head}: its lengths look like {unit}, not {units} (x {factor:g} gives {height_m * factor:.3g} m); "
            + fix.format(unit=unit))


def rotation_between(a, b) -> np.ndarray:
    """(3, 3) the smallest rotation taking unit direction ``a`` (3,) to ``b`` (3,); exactly I when a == b."""
    a = np.asarray(a, float) / np.linalg.norm(a)
    b = np.asarray(b, float) / np.linalg.norm(b)
    if np.array_equal(a, b):
        return np.eye(3)
    v, c = np.cross(a, b), float(a @ b)
    if np.linalg.norm(v) < 1e-12:  # opposite: half a turn about any axis orthogonal to a
        axis = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        axis /= np.linalg.norm(axis)
        return 2.0 * np.outer(axis, axis) - np.eye(3)
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1.0 + c)


@dataclass(frozen=True, eq=False)
class Similarity:
    """``x_internal = scale * rotation @ x_user + translation`` (see the module docstring).

    Attributes:
        scale: metres per user unit (> 0).
        rotation: (3, 3) float, proper rotation, internal from user.
        translation: (3,) float, metres, internal.
    """

    scale: float = 1.0
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    translation: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self):
        R = np.asarray(self.rotation, float).reshape(3, 3)
        t = np.asarray(self.translation, float).reshape(3)
        if not (np.isfinite(self.scale) and self.scale > 0):
            raise CalibError(f"world transform: scale must be positive, got {self.scale}")
        if np.abs(R @ R.T - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0:
            raise CalibError("world transform: rotation is not a proper rotation")
        object.__setattr__(self, "scale", float(self.scale))
        object.__setattr__(self, "rotation", R)
        object.__setattr__(self, "translation", t)

    @classmethod
    def aligning(cls, floor: Plane, scale: float = 1.0) -> "Similarity":
        """The map that sends ``floor`` (user frame) to z = 0 with its normal to +Z, lengths times ``scale``.

        Horizontal position is kept: the user origin lands straight above or below the
        internal origin. A floor that already is z = 0 with scale 1 gives exactly the identity.
        """
        R = rotation_between(floor.normal, [0.0, 0.0, 1.0])
        return cls(scale, R, np.array([0.0, 0.0, -scale * floor.offset]))

    @property
    def is_identity(self) -> bool:
        return self.scale == 1.0 and np.array_equal(self.rotation, np.eye(3)) and not self.translation.any()

    def inverse(self) -> "Similarity":
        Rt = self.rotation.T
        return Similarity(1.0 / self.scale, Rt, -(Rt @ self.translation) / self.scale)

    def points(self, points) -> np.ndarray:
        """(N, 3) or (3,) user -> same shape, internal."""
        p = np.asarray(points, float)
        return self.scale * p @ self.rotation.T + self.translation

    def directions(self, directions) -> np.ndarray:
        """(N, 3) or (3,) directions, user -> internal (rotated only; lengths kept)."""
        return np.asarray(directions, float) @ self.rotation.T

    def length(self, value: float) -> float:
        """A length in user units -> metres (or, for the inverse, back)."""
        return float(value) * self.scale

    def plane(self, plane: Plane) -> Plane:
        """``plane`` in the user frame -> the same plane, internal."""
        n = self.directions(plane.normal)
        return Plane.through(self.points(plane.origin), n)

    def camera(self, cam: Camera) -> Camera:
        """``cam`` calibrated in the user frame -> the same camera, internal (metres).

        With ``x_cam = R x_user + t`` in user units, ``x_cam * scale = R' x_internal + t'``
        where ``R' = R rotation^T`` and ``t' = scale t - R' translation``.
        """
        if self.is_identity:
            return cam
        R = cam.R @ self.rotation.T
        return cam.replace(R=R, t=self.scale * cam.t - R @ self.translation)

    def to_dict(self) -> dict:
        """``{"scale", "rotation", "translation"}`` as plain lists (JSON)."""
        return {"scale": self.scale, "rotation": self.rotation.tolist(), "translation": self.translation.tolist()}

    @classmethod
    def from_dict(cls, d: dict, where: str = "world transform") -> "Similarity":
        try:
            return cls(float(d["scale"]), np.asarray(d["rotation"], float), np.asarray(d["translation"], float))
        except (KeyError, TypeError, ValueError) as e:
            raise CalibError(f"{where}: needs scale, rotation (3x3) and translation (3) ({e!r})") from None

    def matrix(self) -> np.ndarray:
        """(4, 4) float: the homogeneous matrix of ``points``."""
        M = np.eye(4)
        M[:3, :3] = self.scale * self.rotation
        M[:3, 3] = self.translation
        return M
