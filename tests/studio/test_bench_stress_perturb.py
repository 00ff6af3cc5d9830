"""The perturbations of studio stress, against analytic shapes."""

import numpy as np
import pytest

from calib.camera import Camera
from studio.bench.stress import perturb


def disc(r=20, size=80):
    yy, xx = np.mgrid[:size, :size]
    return (yy - size / 2) ** 2 + (xx - size / 2) ** 2 <= r * r


@pytest.mark.parametrize("px", [-3, -1, 1, 3])
def test_erode_dilate_moves_a_disc_boundary_by_px(px):
    m = perturb.erode_dilate(disc(20), px)
    r = np.sqrt(m.sum() / np.pi)
    assert r == pytest.approx(20 + px, abs=0.6)


def test_erode_dilate_zero_is_the_mask():
    assert np.array_equal(perturb.erode_dilate(disc(), 0), disc())


@pytest.mark.parametrize("fraction", [0.05, 0.2])
def test_holes_remove_about_the_fraction_and_only_inside(fraction):
    m0 = disc(25, 100)
    m = perturb.holes(m0, fraction, np.random.default_rng(0))
    assert not (m & ~m0).any()
    removed = 1 - m.sum() / m0.sum()
    assert fraction <= removed < fraction + 0.05


def test_ragged_keeps_the_area_and_roughens_the_boundary():
    m0 = disc(25, 100)
    m = perturb.ragged(m0, 3.0, np.random.default_rng(1))
    assert m.sum() / m0.sum() == pytest.approx(1.0, abs=0.1)
    changed = (m ^ m0).sum()
    assert changed > 0.5 * 2 * np.pi * 25  # most of the boundary moved
    assert not (m & ~perturb.erode_dilate(m0, 12)).any()  # but only near it


def test_cut_limb_cuts_the_extremity():
    m0 = np.zeros((100, 60), bool)
    m0[10:70, 20:40] = True   # a body
    m0[70:95, 28:32] = True   # a leg sticking out below
    m = perturb.cut_limb(m0, 0.2)
    assert not m[90:95].any()            # the leg's end is gone
    assert m[10:60, 20:40].all()         # the body is kept
    assert np.array_equal(perturb.cut_limb(m0, 0.0), m0)


def camera():
    return Camera.look_at([4.0, 0.5, 1.5], [0.0, 0.0, 1.0], image_size=(64, 48))


def test_rotated_turns_by_the_angle_about_the_centre():
    c = camera()
    r = perturb.rotated(c, 2.0, np.random.default_rng(0))
    assert np.allclose(r.center, c.center)
    cos = (np.trace(r.R @ c.R.T) - 1) / 2
    assert np.degrees(np.arccos(np.clip(cos, -1, 1))) == pytest.approx(2.0, abs=1e-6)


def test_translated_moves_the_centre_by_the_distance():
    c = camera()
    t = perturb.translated(c, 0.05, np.random.default_rng(0))
    assert np.linalg.norm(t.center - c.center) == pytest.approx(0.05)
    assert np.allclose(t.R, c.R)


def test_focal_scaled():
    c = camera()
    f = perturb.focal_scaled(c, 1.02)
    assert f.K[0, 0] == pytest.approx(1.02 * c.K[0, 0]) and f.K[1, 1] == pytest.approx(1.02 * c.K[1, 1])
    assert f.K[0, 2] == c.K[0, 2] and np.allclose(f.t, c.t)
