"""A ring of studio cameras around the subject, seeded and framed to fit it.

Cameras stand on a ring around the subject at a random radius and height (uniform
within the given ranges) and look at the subject's mid-height.

Azimuths: a silhouette seen from azimuth a and from a + 180 degrees is nearly the same
outline mirrored, so two cameras facing each other carve almost the same volume. An
evenly spaced ring of an even number of cameras is made of such pairs: 8 cameras give
only 4 distinct silhouette directions. The default ``staggered`` layout spreads the
*directions* (azimuth mod 180) evenly, 180/n apart, and puts every other one on the far
side of the ring: for an odd n that is the evenly spaced ring itself; for 8 cameras it
is 0, 45, 90, 135 degrees on one side and 202.5 ... 337.5 on the other. ``even`` is the
plain evenly spaced ring. Either gets a random azimuth jitter. Each camera's focal length is chosen so that the whole
subject, over every frame, fills ``fill`` of the image in its tighter direction.
Conventions: :mod:`calib.camera`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from calib.camera import Camera
from calib.errors import InputError
from calib.io import Rig
from calib.plane import Plane


@dataclass(frozen=True)
class RingSpec:
    """How to place and frame the cameras.

    Attributes:
        n: number of cameras (named cam00, cam01, ...).
        radius: (min, max) horizontal distance from the subject's centre, metres.
        height: (min, max) camera height above the floor, metres.
        image_size: (width, height) in pixels.
        fill: fraction of the image the subject's extent fills in its tighter direction.
        layout: "staggered" (silhouette directions evenly spread, see the module docstring) or
            "even" (azimuths evenly spread).
        jitter: azimuth jitter as a fraction of the direction spacing 180 / n (uniform, +- half).
        distortion: give each camera a mild random OpenCV distortion (k1, k2, p1, p2).
    """

    n: int = 8
    radius: tuple[float, float] = (3.0, 5.0)
    height: tuple[float, float] = (1.5, 3.0)
    image_size: tuple[int, int] = (640, 480)
    fill: float = 0.8
    layout: str = "staggered"
    jitter: float = 0.3
    distortion: bool = False

    def __post_init__(self):
        if self.n < 1:
            raise InputError(f"camera ring: need at least one camera, got {self.n}")
        for name, (lo, hi) in (("radius", self.radius), ("height", self.height)):
            if not (0 < lo <= hi):
                raise InputError(f"camera ring: {name} range must be 0 < min <= max, got {lo}..{hi}")
        if self.layout not in ("staggered", "even"):
            raise InputError(f"camera ring: layout must be 'staggered' or 'even', got {self.layout!r}")
        w, h = self.image_size
        if w < 8 or h < 8:
            raise InputError(f"camera ring: image size {w}x{h} is too small (at least 8x8)")
        if not (0 < self.fill <= 1):
            raise InputError(f"camera ring: fill must be in (0, 1], got {self.fill}")


def subject_target(points) -> np.ndarray:
    """(P, 3) world subject points -> (3,) world: the centre of their box at mid-height."""
    p = np.asarray(points, float).reshape(-1, 3)
    lo, hi = p.min(axis=0), p.max(axis=0)
    return np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2])


def mild_distortion(rng: np.random.Generator) -> np.ndarray:
    """(5,) float: a mild random OpenCV distortion (k1, k2, p1, p2, k3 = 0)."""
    return np.array([rng.uniform(-0.12, 0.05), rng.uniform(-0.02, 0.02),
                     rng.uniform(-1e-3, 1e-3), rng.uniform(-1e-3, 1e-3), 0.0])


def framing_focal(center, target, points, image_size, fill: float) -> float:
    """The focal length (pixels) at which ``points`` (P, 3) world fill ``fill`` of the image.

    The camera sits at ``center`` (3,) world looking at ``target`` (3,) world with the
    principal point at the image centre; the tighter of the two image directions decides.
    """
    probe = Camera.look_at(center, target, K=np.eye(3), image_size=image_size)
    pc = probe.to_cam(points)
    if np.any(pc[:, 2] < 0.1):
        raise InputError("camera ring: the subject reaches the camera; use a larger radius")
    xy = np.abs(pc[:, :2] / pc[:, 2:3]).max(axis=0)
    w, h = image_size
    return fill * min(0.5 * w / max(xy[0], 1e-9), 0.5 * h / max(xy[1], 1e-9))


def ring_azimuths(n: int, layout: str = "staggered") -> np.ndarray:
    """(n,) float radians before jitter and rotation: camera i's azimuth (module docstring)."""
    i = np.arange(n)
    if layout == "even":
        return i * 2 * np.pi / n
    return i * np.pi / n + np.pi * (i % 2)


def ring_cameras(spec: RingSpec, subject_points, rng: np.random.Generator) -> list[Camera]:
    """The ring's cameras, framed on ``subject_points`` (P, 3) world (the subject over all frames)."""
    points = np.asarray(subject_points, float).reshape(-1, 3)
    target = subject_target(points)
    spacing = np.pi / spec.n
    start = rng.uniform(0, 2 * np.pi)
    w, h = spec.image_size
    cams = []
    for i, base in enumerate(ring_azimuths(spec.n, spec.layout)):
        az = start + base + spec.jitter * spacing * rng.uniform(-0.5, 0.5)
        r = rng.uniform(*spec.radius)
        z = rng.uniform(*spec.height)
        center = np.array([target[0] + r * np.cos(az), target[1] + r * np.sin(az), z])
        f = framing_focal(center, target, points, spec.image_size, spec.fill)
        K = [[f, 0, (w - 1) / 2], [0, f, (h - 1) / 2], [0, 0, 1]]
        dist = mild_distortion(rng) if spec.distortion else np.zeros(5)
        cams.append(Camera.look_at(center, target, K=K, image_size=spec.image_size, dist=dist,
                                   name=f"cam{i:02d}"))
    return cams


def ring_rig(spec: RingSpec, subject_points, seed: int) -> Rig:
    """A :class:`calib.io.Rig` of :func:`ring_cameras` with the floor z = 0, from ``seed``."""
    cams = ring_cameras(spec, subject_points, np.random.default_rng(seed))
    return Rig({c.name: c for c in cams}, floor=Plane.floor())
