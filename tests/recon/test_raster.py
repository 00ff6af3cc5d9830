import numpy as np

from calib.camera import Camera
from recon.raster import rasterize_silhouette, rasterize_triangles


def _brute_force(tris, w, h):
    """(F, 3, 2) -> (H, W) bool: pixel centres inside or on an edge of any triangle (edge functions)."""
    yy, xx = np.mgrid[0:h, 0:w].astype(float)
    out = np.zeros((h, w), bool)
    for a, b, c in tris:
        area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        if abs(area) <= 1e-12:
            continue
        e = [(q[0] - p[0]) * (yy - p[1]) - (q[1] - p[1]) * (xx - p[0]) for p, q in ((a, b), (b, c), (c, a))]
        out |= (np.min(e, axis=0) >= -1e-9) | (np.max(e, axis=0) <= 1e-9)
    return out


def test_matches_brute_force_on_random_and_pixel_aligned_triangles():
    rng = np.random.default_rng(0)
    small = rng.uniform(-5, 45, (300, 1, 2)) + rng.uniform(-4, 4, (300, 3, 2))
    aligned = rng.integers(-2, 34, (300, 3, 2)).astype(float)  # vertices and edges on pixel centres
    for tris in (small, aligned):
        np.testing.assert_array_equal(rasterize_triangles(tris, (40, 30)), _brute_force(tris, 40, 30))


def test_overlaps_do_not_cancel_and_nothing_is_drawn_off_image():
    tri = np.array([[[2.0, 2.0], [20.0, 2.0], [2.0, 20.0]]])
    twice = rasterize_triangles(np.concatenate([tri, tri]), (16, 16))
    np.testing.assert_array_equal(twice, rasterize_triangles(tri, (16, 16)))
    assert not rasterize_triangles(tri + 100, (16, 16)).any()
    assert rasterize_triangles(np.full((1, 3, 2), np.nan), (4, 4)).shape == (4, 4)


def test_silhouette_of_a_square_facing_the_camera():
    cam = Camera.look_at([0, -5, 1], [0, 0, 1], image_size=(64, 48), fov_deg=40)
    v = np.array([[-0.5, 0, 0.5], [0.5, 0, 0.5], [0.5, 0, 1.5], [-0.5, 0, 1.5]])
    mask = rasterize_silhouette(v, [[0, 1, 2], [0, 2, 3]], cam)
    side = cam.K[0, 0] * 1.0 / 5.0  # pixels across one metre at 5 m
    assert abs(mask.sum() - side * side) < 2 * side + 2
