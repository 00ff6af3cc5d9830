"""Canonical and floor shadows of a sphere against their geometric radii."""

import numpy as np
import pytest

from calib.camera import Camera
from calib.plane import Plane
from calib.virtual import CanonicalFrame
from recon.shadow import canonical_shadow, floor_shadow, project_to_floor
from tests.recon.shapes import sphere


@pytest.mark.parametrize("light", [[3.0, 1.0, 2.5], [-2.0, -2.5, 0.9], [0.5, 4.0, 4.0]])
def test_canonical_shadow_of_a_sphere_is_the_predicted_disc(light):
    frame = CanonicalFrame(g=[0.2, -0.1, 0.0], h=1.0, n=128, pad=1.3)
    r = 0.3
    v, f = sphere(r, center=frame.center, subdivisions=5)
    shadow = canonical_shadow(v, f, frame, light)
    d = np.linalg.norm(frame.center - np.asarray(light))
    rho = r * d / np.sqrt(d * d - r * r)  # tangent cone cut by the plane through O facing L
    expected = rho * frame.n / frame.side
    measured = np.sqrt(shadow.sum() / np.pi)
    assert measured == pytest.approx(expected, abs=1.0)
    yy, xx = np.nonzero(shadow)
    assert abs(xx.mean() - 63.5) < 1 and abs(yy.mean() - 63.5) < 1  # centred on O


def test_floor_shadow_of_a_sphere_under_a_light_above():
    r, c, L = 0.25, np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, 3.0])
    v, f = sphere(r, center=c, subdivisions=5)
    top = Camera.look_at([0, 0, 6.0], [0, 0, 0], up=(0, 1, 0), fov_deg=30, image_size=(400, 400))
    shadow = floor_shadow(v, f, L, Plane.floor(), top)
    d = L[2] - c[2]
    radius = L[2] * np.tan(np.arcsin(r / d))  # cone from L tangent to the sphere, cut by z = 0
    px = radius * top.K[0, 0] / 6.0
    assert np.sqrt(shadow.sum() / np.pi) == pytest.approx(px, abs=1.0)


def test_vertices_above_the_light_cast_nothing():
    hit = project_to_floor([[0, 0, 1.0], [0, 0, 3.0]], [1.0, 0, 2.0], Plane.floor())
    assert np.allclose(hit[0], [-1.0, 0, 0]) and np.isnan(hit[1]).all()
