"""g and h from a hull, the floor estimate, and the output-driven resolution."""

import numpy as np
import pytest

from calib.plane import Plane
from recon.resolution import choose_resolution
from recon.shapes import capsule_person, ring_cameras
from recon.subject import estimate_floor, ring_up, subject_root


def test_root_and_height_of_a_person():
    v, f = capsule_person(height=1.8, g=(0.3, -0.2), stride=0.0)
    g, h = subject_root(v, Plane.floor())
    assert h == pytest.approx(1.8, abs=1e-6)
    assert np.allclose(g, [0.3, -0.2, 0.0], atol=0.02)


def test_floor_estimate_from_a_tilted_ring():
    cams = ring_cameras(8, height=1.5, target=(0, 0, 1.0))
    lowest = np.array([[0.1, 0.0, 0.02], [0.0, 0.1, -0.01], [0.0, 0.0, 0.0], [0.2, 0.1, 0.01]])
    est = estimate_floor(lowest, cams)
    assert np.allclose(est.plane.normal, [0, 0, 1], atol=1e-6)
    assert -0.01 <= est.plane.offset <= 0.0
    assert "floor estimated" in est.how
    up, how = ring_up(ring_cameras(6, jitter=0.5))  # uneven heights: the level x axes still give up
    assert np.allclose(up, [0, 0, 1], atol=1e-6) and "x axes" in how
    up, how = ring_up(cams[:1])
    assert up[2] > 0.9 and "image-up" in how


def test_resolution_follows_the_finest_output():
    cams = ring_cameras(4, radius=4.0, image_size=(640, 480))
    center = np.array([0, 0, 0.9])
    coarse = choose_resolution(center, 1.8, 64, 1.3, [], cams)
    fine = choose_resolution(center, 1.8, 512, 1.3, [], cams)
    assert coarse.voxel_size == pytest.approx(1.3 * 1.8 / 64)
    assert fine.voxel_size == pytest.approx(fine.input_pixel)  # no finer than the masks
    assert "texel" in coarse.reason
    assert fine.triangle_budget(2.0) > coarse.triangle_budget(2.0)
