import numpy as np
import pytest

from studio.canonical.illumination import (DISC_K, disc_map, illumination_channels, light_geometry,
                                           n_channels)

O = np.array([0.0, 0.0, 0.9])
C = np.array([4.0, 0.0, 1.5])  # camera on +x: longitude 0


def _light(theta_deg, dist=3.0, z=2.5):
    a = np.radians(theta_deg)
    return O + [dist * np.cos(a), dist * np.sin(a), 0] + [0, 0, z - O[2]]


def _centroid_column(m):
    """Circular mean column of a disc map (handles the wrap at +-180 deg)."""
    n = m.shape[1]
    ang = (np.arange(n) + 0.5) / n * 2 * np.pi
    w = m.sum(axis=0)
    return (np.angle((w * np.exp(1j * ang)).sum()) % (2 * np.pi)) / (2 * np.pi) * n - 0.5


@pytest.mark.parametrize("theta", [0.0, 45.0, 90.0, 135.0, 170.0])
def test_disc_moves_with_theta(theta):
    n = 64
    geom = light_geometry(_light(theta), C, O)
    assert geom.theta == pytest.approx(theta, abs=1e-6)
    m = illumination_channels(geom, n)[0]
    expected = (theta + 180.0) / 360.0 * n - 0.5  # column of longitude theta
    assert _centroid_column(m) == pytest.approx(expected, abs=0.6)
    rows = np.flatnonzero(m.any(axis=1))
    el_row = (90.0 - geom.light_elevation) / 180.0 * n - 0.5
    assert rows.min() <= el_row <= rows.max()


def test_rotating_light_by_theta_shifts_the_map_by_theta():
    n = 72  # 5 degrees per column
    a = illumination_channels(light_geometry(_light(20.0), C, O), n)[0]
    b = illumination_channels(light_geometry(_light(65.0), C, O), n)[0]
    np.testing.assert_array_equal(np.roll(a, 9, axis=1), b)


def test_disc_radius_is_inversely_proportional_to_distance():
    near = light_geometry(_light(60.0, dist=2.0, z=O[2]), C, O)
    far = light_geometry(_light(60.0, dist=4.0, z=O[2]), C, O)
    n = 256
    wn = illumination_channels(near, n)[0].sum(axis=1).max()  # widest row = diameter at the equator
    wf = illumination_channels(far, n)[0].sum(axis=1).max()
    assert wn / wf == pytest.approx(2.0, rel=0.1)
    assert wn == pytest.approx(2 * DISC_K / near.light_distance / (2 * np.pi) * n, abs=2)


def test_camera_variant_adds_the_camera_elevation():
    geom = light_geometry(_light(90.0), C, O)
    maps = illumination_channels(geom, 64, "light+camera")
    assert maps.shape == (2, 64, 64) and n_channels("light+camera") == 2
    high = illumination_channels(light_geometry(_light(90.0), C + [0, 0, 2.0], O), 64, "light+camera")[1]
    row = lambda m: np.flatnonzero(m.any(axis=1)).mean()
    assert row(high) < row(maps[1])  # a higher camera sits higher on the map
    assert disc_map(8, 0, 0, 0.01).sum() >= 1  # a far light still lights a texel
