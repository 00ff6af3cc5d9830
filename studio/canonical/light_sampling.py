"""The paper's App. C point lights: the one sampler of training data, evals and benches.

A light stands at a horizontal distance of 2-5 m from the subject's hip (or floor contact
point), 1.75-3.5 m above the floor, at a uniform azimuth (or at one the caller chooses,
e.g. a camera's azimuth plus a camera-light angle). The training data's cameras stand on
the same ring (with the dataset's own radius and height ranges).

Azimuths are measured in the floor plane from :func:`floor_azimuth_axes`' first axis
towards its second: for the default floor z = 0, from +X towards +Y.
"""

from __future__ import annotations

import numpy as np

from calib.plane import Plane

LIGHT_RADIUS = (2.0, 5.0)  # metres, horizontal distance from the subject
LIGHT_HEIGHT = (1.75, 3.5)  # metres above the floor


def floor_azimuth_axes(normal) -> tuple[np.ndarray, np.ndarray]:
    """(3,) world floor normal -> two (3,) world unit axes spanning the floor: world X projected
    onto the floor (world Y if X is nearly along the normal), and normal x that axis.

    For the floor z = 0 they are exactly +X and +Y.
    """
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    ref = np.eye(3)[0] if abs(n[0]) < 0.9 else np.eye(3)[1]
    e1 = ref - (ref @ n) * n
    e1 = e1 / np.linalg.norm(e1)
    return e1, np.cross(n, e1)


def appc_lights(rng: np.random.Generator, center, n: int = 1, azimuth=None, floor: Plane = Plane.floor(),
                radius=LIGHT_RADIUS, height=LIGHT_HEIGHT) -> np.ndarray:
    """(K, 3) world point lights around ``center`` (3,) world (the hip or g), paper App. C.

    ``azimuth``: None draws ``n`` uniform azimuths first; else (K,) or a scalar, radians.
    Then the K radii are drawn, then the K heights above ``floor`` (in that order, so one
    light at a given azimuth draws exactly ``rng.uniform(*radius)`` then
    ``rng.uniform(*height)``). ``radius``, ``height``: (lo, hi) metres.
    """
    az = rng.uniform(0.0, 2 * np.pi, n) if azimuth is None else np.atleast_1d(np.asarray(azimuth, float))
    r = rng.uniform(*radius, len(az))
    z = rng.uniform(*height, len(az))
    e1, e2 = floor_azimuth_axes(floor.normal)
    base = floor.project_points(np.asarray(center, float)[None])[0]
    return (base + (r * np.cos(az))[:, None] * e1 + (r * np.sin(az))[:, None] * e2
            + z[:, None] * floor.normal)
