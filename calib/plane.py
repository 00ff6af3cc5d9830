"""Planes in the world frame (the floor, canonical planes, walls)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from calib.errors import CalibError


@dataclass(frozen=True, eq=False)
class Plane:
    """The plane ``normal . x = offset`` (normal is unit length, world frame).

    Attributes:
        normal: (3,) float, world, unit.
        offset: signed distance of the plane from the origin along ``normal`` (metres).
    """

    normal: np.ndarray
    offset: float = 0.0

    def __post_init__(self):
        n = np.array(self.normal, dtype=float).reshape(-1)
        if n.shape != (3,) or not np.all(np.isfinite(n)) or np.linalg.norm(n) < 1e-9:
            raise CalibError(f"floor: normal must be three finite numbers, not all zero; got {self.normal}")
        if not np.isfinite(self.offset):
            raise CalibError("floor: offset is not finite")
        if abs(np.linalg.norm(n) - 1.0) > 1e-12:  # a unit normal is kept as it is (saved and loaded exactly)
            n = n / np.abs(n).max()  # first to about 1: the norm of a huge normal would overflow
            n = n / np.linalg.norm(n)
        n.setflags(write=False)
        object.__setattr__(self, "normal", n)
        object.__setattr__(self, "offset", float(self.offset))

    @classmethod
    def floor(cls) -> "Plane":
        """The default floor z = 0."""
        return cls(np.array([0.0, 0.0, 1.0]), 0.0)

    @classmethod
    def through(cls, point, normal) -> "Plane":
        """The plane through ``point`` (3,) world with ``normal`` (3,) world."""
        n = np.asarray(normal, float)
        n = n / np.linalg.norm(n)
        return cls(n, float(n @ np.asarray(point, float)))

    @property
    def origin(self) -> np.ndarray:
        """(3,) float, world: the plane's point closest to the world origin."""
        return self.normal * self.offset

    def signed_distance(self, points) -> np.ndarray:
        """(N, 3) world -> (N,) signed distance along ``normal``."""
        return np.asarray(points, float).reshape(-1, 3) @ self.normal - self.offset

    def project_points(self, points) -> np.ndarray:
        """(N, 3) world -> (N, 3) world: orthogonal projection onto the plane."""
        p = np.asarray(points, float).reshape(-1, 3)
        return p - self.signed_distance(p)[:, None] * self.normal

    def intersect_rays(self, origins, directions) -> np.ndarray:
        """Rays ``origins`` (N, 3) or (3,) world + s * ``directions`` (N, 3) world, s > 0 -> (N, 3) hits.

        Rays parallel to the plane, or that meet it behind their origin, give NaN rows.
        """
        d = np.asarray(directions, float).reshape(-1, 3)
        o = np.broadcast_to(np.asarray(origins, float), d.shape)
        denom = d @ self.normal
        with np.errstate(divide="ignore", invalid="ignore"):
            s = (self.offset - o @ self.normal) / denom
        bad = (np.abs(denom) < 1e-12) | ~(s > 0)
        hit = o + s[:, None] * d
        hit[bad] = np.nan
        return hit

    def to_dict(self) -> dict:
        return {"normal": [float(v) for v in self.normal], "offset": self.offset}
