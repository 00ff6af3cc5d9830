import cv2
import numpy as np
import pytest

from calib.camera import Camera
from calib.errors import CalibError
from calib.plane import Plane

DIST = [-0.2, 0.05, 0.001, -0.002, 0.01]


def _cam(dist=DIST):
    return Camera.look_at([2.0, -3.0, 1.5], [0, 0, 0.9], K=[[800, 0, 330], [0, 790, 235], [0, 0, 1]],
                          dist=dist, image_size=(640, 480), name="c")


def _points(n=200, seed=0):
    return np.random.default_rng(seed).uniform([-0.6, -0.6, 0], [0.6, 0.6, 1.8], size=(n, 3))


def test_rotation_is_orthonormal_and_centre():
    cam = _cam()
    np.testing.assert_allclose(cam.R @ cam.R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(cam.R) == pytest.approx(1.0)
    np.testing.assert_allclose(cam.center, [2.0, -3.0, 1.5], atol=1e-12)
    np.testing.assert_allclose(cam.world_from_cam @ cam.cam_from_world, np.eye(4), atol=1e-12)


@pytest.mark.parametrize("dist", [np.zeros(5), DIST, DIST + [0.001, 0.0005, 0.0002]])
def test_project_matches_cv2(dist):  # (OpenCV ignores skew, so K has none here)
    cam = _cam(dist)
    pts = _points()
    rvec, _ = cv2.Rodrigues(cam.R)
    uv, _ = cv2.projectPoints(pts, rvec, cam.t, cam.K, cam.dist)
    np.testing.assert_allclose(cam.project(pts), uv.reshape(-1, 2), atol=1e-6)


def test_project_then_unproject():
    cam = _cam()
    pts = _points()
    uv, depth = cam.project_with_depth(pts)
    np.testing.assert_allclose(cam.unproject(uv, depth), pts, atol=1e-7)
    rays = cam.rays(uv)
    np.testing.assert_allclose(np.linalg.norm(rays, axis=1), 1.0)
    expected = (pts - cam.center) / np.linalg.norm(pts - cam.center, axis=1, keepdims=True)
    np.testing.assert_allclose(rays, expected, atol=1e-8)


def test_distort_undistort_pixels_round_trip():
    cam = _cam()
    ideal = cam.project(_points(), distort=False)
    np.testing.assert_allclose(cam.undistort_pixels(cam.distort_pixels(ideal)), ideal, atol=1e-6)
    np.testing.assert_allclose(cam.distort_pixels(ideal), cam.project(_points()), atol=1e-9)


def test_floor_and_plane_intersection():
    cam = _cam()
    on_floor = np.c_[_points()[:, :2], np.zeros(200)]
    np.testing.assert_allclose(cam.intersect_floor(cam.project(on_floor)), on_floor, atol=1e-7)
    wall = Plane([1.0, 0.0, 0.0], -0.4)  # x = -0.4; rays heading towards -x meet it in front
    hits = cam.intersect_plane(cam.project(on_floor), wall)
    ahead = (on_floor - cam.center)[:, 0] < 0
    assert ahead.any() and np.all(np.isnan(hits[~ahead]))
    np.testing.assert_allclose(hits[ahead, 0], -0.4, atol=1e-9)
    d_hit = hits[ahead] - cam.center
    d_pt = on_floor[ahead] - cam.center
    np.testing.assert_allclose(np.cross(d_hit, d_pt), 0, atol=1e-6)  # on the same ray


def test_behind_camera_is_nan():
    cam = _cam()
    behind = cam.center + 1.0 * (cam.center - [0, 0, 0.9])
    assert np.all(np.isnan(cam.project(behind[None])))


def test_pixel_centre_convention_and_scaled():
    cam = Camera.look_at([0, -3, 1], [0, 0, 1], image_size=(64, 48))
    np.testing.assert_allclose(cam.project([[0, 0, 1]]), [[31.5, 23.5]], atol=1e-9)
    big = cam.scaled(2.0)
    assert big.image_size == (128, 96)
    np.testing.assert_allclose(big.project([[0, 0, 1]]), [[63.5, 47.5]], atol=1e-9)
    assert cam.in_image([[-0.5, -0.5], [63.49, 47.49]]).all() and not cam.in_image([[63.5, 0]]).any()


def test_immutable():
    cam = _cam()
    with pytest.raises(ValueError):
        cam.K[0, 0] = 1.0
    with pytest.raises(AttributeError):
        cam.K = np.eye(3)


@pytest.mark.parametrize("change, message", [
    ({"R": np.diag([1.0, 1.0, 1.001])}, "not orthonormal"),
    ({"R": np.diag([1.0, 1.0, -1.0])}, "det -1"),
    ({"K": [[0, 0, 1], [0, 1, 1], [0, 0, 1]]}, "non-positive focal length"),
    ({"t": [0, np.nan, 0]}, "NaN"),
    ({"dist": [0.1, 0.2, 0.3]}, "3 coefficients"),
    ({"dist": [0.0] * 12 + [0.01, 0.0]}, "tilted-sensor"),
    ({"image_size": (0, 48)}, "image_size"),
])
def test_validation(change, message):
    with pytest.raises(CalibError, match=message) as e:
        _cam().replace(**change)
    assert "'c'" in str(e.value) and "\n" not in str(e.value)
