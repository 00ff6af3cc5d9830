"""recon.diagnose: the cameras' diagnostics of a hull (coverage, whole views, silhouette directions)."""

import numpy as np
import pytest

from calib.camera import Camera
from recon.diagnose import hull_coverage, sees_whole, silhouette_directions
from recon.raster import rasterize_silhouette


def ring(azimuths, radius=4.0):
    return [Camera.look_at([radius * np.cos(np.radians(a)), radius * np.sin(np.radians(a)), 1.5], [0, 0, 1],
                           image_size=(64, 48), name=f"c{i}") for i, a in enumerate(azimuths)]


@pytest.mark.parametrize("azimuths, expected", [
    ([0, 90, 180, 270], 2),                                  # an even ring of 4: two pairs facing each other
    ([0, 45, 90, 135, 202.5, 247.5, 292.5, 337.5], 8),       # staggered 8
    (list(np.arange(8) * 45.0), 4),                          # even 8
    (list(np.arange(16) * 11.25 + 180.0 * (np.arange(16) % 2)), 8),  # 16 directions 11.25 apart, at 15 deg
    ([30], 1), ([], 0),
])
def test_silhouette_directions(azimuths, expected):
    assert silhouette_directions(ring(azimuths), [0.0, 0.0, 1.0]) == expected


def test_sees_whole():
    m = np.zeros((10, 12), bool)
    assert not sees_whole(m)
    m[3:6, 4:8] = True
    assert sees_whole(m)
    m[0, 5] = True
    assert not sees_whole(m)


def box(lo, hi):
    """A closed box mesh: (8, 3) vertices, (12, 3) faces."""
    v = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])], float)
    f = [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6],
         [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]]
    return v, np.array(f)


def test_hull_coverage_names_the_camera_whose_mask_the_hull_misses():
    cams = ring([0, 90, 200])
    v, f = box([-0.2, -0.2, 0.5], [0.2, 0.2, 1.5])
    masks = [rasterize_silhouette(v, f, c) for c in cams]
    wide = box([-0.4, -0.4, 0.3], [0.4, 0.4, 1.7])
    masks[2] = rasterize_silhouette(*wide, cams[2])  # a camera that sees more than the hull explains
    cover = hull_coverage(v, f, cams, masks)
    assert cover["c0"] == pytest.approx(1.0) and cover["c1"] == pytest.approx(1.0)
    assert cover["c2"] < 0.6
    assert np.isnan(hull_coverage(v, f, cams[:1], [np.zeros((48, 64), bool)])["c0"])
