"""The illumination channel (paper App. B; docs/design.md).

An equirectangular N x N map of the directions seen from the body centre O:
column = longitude measured from the camera's azimuth (the camera is at longitude 0,
the image centre column; longitude grows with the column), row = latitude
(+90 deg at row 0, -90 deg at the last row). The light is a filled disc (a spherical
cap) of angular radius ``k / |L - O|`` radians around the direction of L. Rotating
the light about the vertical by the camera-light planar angle theta moves the disc
along the columns by ``theta / 360 * N``.

The ``"light+camera"`` variant adds a second map with the camera as a disc at
longitude 0 and its true elevation (the paper's channels don't say how high the
camera is), for the ablation.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

DISC_K = 1.0  # radians * metres: the disc's angular radius is DISC_K / |L - O|
CAMERA_DISC_RAD = np.radians(8.0)
VARIANTS = ("light", "light+camera")


@dataclass(frozen=True)
class LightGeometry:
    """Where the light and camera are as seen from O (angles in degrees, distances in metres).

    Attributes:
        longitude: light azimuth minus camera azimuth, in (-180, 180].
        theta: |longitude|, the camera-light planar angle in [0, 180] (the paper's Fig. 6 axis).
        light_elevation: elevation of L above O's horizontal plane.
        camera_elevation: elevation of C above O's horizontal plane.
        light_distance: |L - O|.
        camera_distance: |C - O|.
    """

    longitude: float
    theta: float
    light_elevation: float
    camera_elevation: float
    light_distance: float
    camera_distance: float

    def to_dict(self) -> dict:
        return {k: float(v) for k, v in asdict(self).items()}


def _azimuth_elevation(vec, up):
    """(3,) world direction -> (azimuth rad about up, elevation rad, length)."""
    v = np.asarray(vec, float)
    dist = np.linalg.norm(v)
    el = np.arcsin(np.clip(v @ up / dist, -1, 1))
    ref = np.array([1.0, 0.0, 0.0]) if abs(up[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = ref - (ref @ up) * up
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(up, e1)
    return np.arctan2(v @ e2, v @ e1), el, dist


def light_geometry(light, camera_center, center, up=(0.0, 0.0, 1.0)) -> LightGeometry:
    """L, C, O (3,) world -> the angles the illumination channel encodes."""
    up = np.asarray(up, float) / np.linalg.norm(up)
    O = np.asarray(center, float)
    az_l, el_l, d_l = _azimuth_elevation(np.asarray(light, float) - O, up)
    az_c, el_c, d_c = _azimuth_elevation(np.asarray(camera_center, float) - O, up)
    lon = np.degrees(np.angle(np.exp(1j * (az_l - az_c))))
    if lon <= -180.0:
        lon += 360.0
    return LightGeometry(float(lon), float(abs(lon)), float(np.degrees(el_l)), float(np.degrees(el_c)),
                         float(d_l), float(d_c))


def _grid(n: int):
    """Longitudes and latitudes (radians) of the texel centres of an n x n equirectangular map."""
    lon = (np.arange(n) + 0.5) / n * 2 * np.pi - np.pi
    lat = np.pi / 2 - (np.arange(n) + 0.5) / n * np.pi
    return np.meshgrid(lon, lat)


def disc_map(n: int, longitude_deg: float, elevation_deg: float, radius_rad: float) -> np.ndarray:
    """(n, n) float32: 1 inside the spherical cap of ``radius_rad`` around (longitude, elevation).

    The radius is at least 1.2 pi / n, so a far light still lights its nearest texel.
    """
    radius_rad = max(radius_rad, 1.2 * np.pi / n)
    lon, lat = _grid(n)
    lo, la = np.radians(longitude_deg), np.radians(elevation_deg)
    cos_d = np.sin(lat) * np.sin(la) + np.cos(lat) * np.cos(la) * np.cos(lon - lo)
    return (cos_d >= np.cos(radius_rad)).astype(np.float32)


def illumination_channels(geom: LightGeometry, n: int, variant: str = "light",
                          k: float = DISC_K) -> np.ndarray:
    """The illumination input: (1, n, n) float32 for ``"light"``, (2, n, n) for ``"light+camera"``."""
    if variant not in VARIANTS:
        raise ValueError(f"unknown illumination variant {variant!r}; expected one of {VARIANTS}")
    radius = k / max(geom.light_distance, 1e-6)
    maps = [disc_map(n, geom.longitude, geom.light_elevation, radius)]
    if variant == "light+camera":
        maps.append(disc_map(n, 0.0, geom.camera_elevation, CAMERA_DISC_RAD))
    return np.stack(maps)


def n_channels(variant: str) -> int:
    """How many illumination maps a variant has."""
    if variant not in VARIANTS:
        raise ValueError(f"unknown illumination variant {variant!r}; expected one of {VARIANTS}")
    return 1 if variant == "light" else 2
