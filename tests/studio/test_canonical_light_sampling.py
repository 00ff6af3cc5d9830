"""The one App. C light sampler: ranges, draw order, and a tilted floor."""

import numpy as np

from calib.plane import Plane
from studio.canonical.light_sampling import LIGHT_HEIGHT, LIGHT_RADIUS, appc_lights, floor_azimuth_axes


def test_lights_follow_the_paper():
    g = np.array([0.5, -0.2, 0.0])
    L = appc_lights(np.random.default_rng(1), g, 200)
    r = np.linalg.norm(L[:, :2] - g[:2], axis=1)
    assert L.shape == (200, 3)
    assert LIGHT_RADIUS[0] <= r.min() and r.max() <= LIGHT_RADIUS[1]
    assert LIGHT_HEIGHT[0] <= L[:, 2].min() and L[:, 2].max() <= LIGHT_HEIGHT[1]


def test_one_light_at_an_azimuth_draws_radius_then_height():
    hip, az = np.array([0.3, 0.1, 0.9]), 0.7
    rng = np.random.default_rng(5)
    r, z = rng.uniform(*LIGHT_RADIUS), rng.uniform(*LIGHT_HEIGHT)
    expected = [hip[0] + r * np.cos(az), hip[1] + r * np.sin(az), z]  # azimuth from +X towards +Y
    np.testing.assert_array_equal(appc_lights(np.random.default_rng(5), hip, azimuth=az)[0], expected)


def test_a_tilted_floor_keeps_the_ranges_in_its_own_plane():
    up = np.array([0.2, -0.3, 0.9]) / np.linalg.norm([0.2, -0.3, 0.9])
    floor = Plane(up, 0.4)
    e1, e2 = floor_azimuth_axes(up)
    np.testing.assert_allclose([e1 @ up, e2 @ up, e1 @ e2], 0, atol=1e-12)
    g = floor.project_points([[1.0, 2.0, 0.0]])[0]
    L = appc_lights(np.random.default_rng(0), g, 100, floor=floor)
    height = floor.signed_distance(L)
    across = np.linalg.norm((L - g) - np.outer((L - g) @ up, up), axis=1)
    assert LIGHT_HEIGHT[0] <= height.min() and height.max() <= LIGHT_HEIGHT[1]
    assert LIGHT_RADIUS[0] <= across.min() and across.max() <= LIGHT_RADIUS[1]
