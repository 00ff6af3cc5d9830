"""Gobo placement: the unit quad lands on CanonicalFrame.gobo_corners; texture rows flip for Blender."""

import numpy as np

from calib.virtual import CanonicalFrame
from studio.render.gobo import QUAD, gobo_distance, gobo_matrix, texture_rgba

FRAME = CanonicalFrame(np.array([0.3, -0.2, 0.0]), 1.75, n=64)
LIGHT = np.array([-1.5, -1.2, 3.5])


def test_matrix_puts_the_quad_on_the_similar_triangle_corners():
    d = 1.7
    M = gobo_matrix(FRAME, LIGHT, d)
    corners = (np.c_[QUAD, np.ones(4)] @ M.T)[:, :3]
    np.testing.assert_allclose(corners, FRAME.gobo_corners(LIGHT, d), atol=1e-9)
    assert np.linalg.det(M[:3, :3]) > 0  # a rotation and uniform scale, no mirror
    normal = M[:3, 2] / np.linalg.norm(M[:3, 2])
    assert normal @ (LIGHT - M[:3, 3]) > 0  # faces the light


def test_gobo_sits_between_the_light_and_the_whole_subject():
    d = gobo_distance(FRAME, LIGHT)
    dist = np.linalg.norm(FRAME.center - LIGHT)
    assert 0 < d <= dist - 0.5 * FRAME.side + 1e-9
    # every point within side / 2 of the body centre is beyond the gobo's plane
    n = (FRAME.center - LIGHT) / dist
    rng = np.random.default_rng(0)
    pts = FRAME.center + rng.normal(size=(500, 3)) * 0.3
    pts = pts[np.linalg.norm(pts - FRAME.center, axis=1) <= 0.5 * FRAME.side]
    assert np.all((pts - LIGHT) @ n > d)


def test_texture_rows_flip_to_blender_bottom_up():
    tex = np.zeros((4, 4), np.uint8)
    tex[0, 1] = 255  # top row, second column
    px = texture_rgba(tex).reshape(4, 4, 4)
    assert px[3, 1, 0] == 1.0 and px[3, 1, 3] == 1.0 and px.sum() == 4.0
