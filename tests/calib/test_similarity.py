import numpy as np
import pytest

from calib.camera import Camera
from calib.errors import CalibError
from calib.plane import Plane
from calib.similarity import Similarity, metres_per_unit, rotation_between


def _random_rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def test_rotation_between_maps_a_to_b_and_is_exact_for_equal_directions():
    rng = np.random.default_rng(0)
    for _ in range(5):
        a, b = rng.normal(size=3), rng.normal(size=3)
        R = rotation_between(a, b)
        assert np.allclose(R @ (a / np.linalg.norm(a)), b / np.linalg.norm(b))
        assert np.allclose(R @ R.T, np.eye(3)) and np.linalg.det(R) == pytest.approx(1)
    assert np.array_equal(rotation_between([0, 0, 1], [0, 0, 1]), np.eye(3))
    assert np.allclose(rotation_between([0, 0, -1], [0, 0, 1]) @ [0, 0, -1], [0, 0, 1])


def test_aligning_sends_the_floor_to_z0_and_identity_stays_exact():
    assert Similarity.aligning(Plane.floor()).is_identity
    floor = Plane(np.array([0.3, -0.2, 0.9]), 2.5)
    S = Similarity.aligning(floor, scale=0.001)
    p = floor.origin + np.cross(floor.normal, [1, 0, 0]) * 3.0  # a point on the floor
    assert S.points(p)[2] == pytest.approx(0, abs=1e-12)
    assert np.allclose(S.plane(floor).normal, [0, 0, 1]) and S.plane(floor).offset == pytest.approx(0, abs=1e-12)
    above = floor.origin + 1000.0 * floor.normal  # 1000 units = 1 m above
    assert S.points(above)[2] == pytest.approx(1.0)


def test_camera_projects_the_same_pixels_in_both_frames():
    rng = np.random.default_rng(1)
    S = Similarity(0.01, _random_rotation(rng), rng.normal(size=3))
    cam = Camera.look_at([300.0, -200.0, 150.0], [0, 0, 80.0], image_size=(64, 48), name="c")  # centimetres
    pts = rng.normal(size=(20, 3)) * 50 + [0, 0, 80]
    moved = S.camera(cam)
    assert np.allclose(moved.project(S.points(pts)), cam.project(pts))
    assert np.allclose(moved.center, S.points(cam.center))
    back = S.inverse()
    assert np.allclose(back.points(S.points(pts)), pts)


def test_round_trip_and_bad_values():
    S = Similarity(2.0, rotation_between([1, 0, 0], [0, 1, 0]), [1, 2, 3])
    T = Similarity.from_dict(S.to_dict())
    assert np.allclose(T.matrix(), S.matrix())
    with pytest.raises(CalibError, match="scale"):
        Similarity(0.0)
    with pytest.raises(CalibError, match="rotation"):
        Similarity(1.0, np.diag([1.0, 1.0, -1.0]))
    assert metres_per_unit("mm") == 0.001
    with pytest.raises(CalibError, match="units must be one of"):
        metres_per_unit("furlong")
