import cv2
import numpy as np
import pytest

from calib.errors import CalibError
from calib.importers.middlebury import load_middlebury_par


def _cv2_project(cam, pts):
    rvec, _ = cv2.Rodrigues(cam.R)
    uv, _ = cv2.projectPoints(pts, rvec, cam.t, cam.K, cam.dist)
    return uv.reshape(-1, 2)


def _random_rotation(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _write_par(path, cams):
    lines = [str(len(cams))]
    for name, K, R, t in cams:
        vals = np.r_[K.ravel(), R.ravel(), t]
        lines.append(name + " " + " ".join(repr(float(v)) for v in vals))
    path.write_text("\n".join(lines) + "\n")


def test_synthetic_par_matches_cv2(tmp_path):
    rng = np.random.default_rng(0)
    cams = []
    for i in range(3):
        K = np.array([[800.0 + 10 * i, 0.0, 319.5], [0.0, 805.0, 239.5], [0.0, 0.0, 1.0]])
        cams.append((f"view{i:02d}.png", K, _random_rotation(rng), rng.normal(size=3) + [0, 0, 4]))
    par = tmp_path / "toy_par.txt"
    _write_par(par, cams)
    rig = load_middlebury_par(par, image_size=(640, 480))
    assert rig.names == ["view00", "view01", "view02"]
    pts = rng.normal(size=(50, 3))
    for name, K, R, t in cams:
        cam = rig[name.removesuffix(".png")]
        assert cam.image_size == (640, 480)
        np.testing.assert_allclose(cam.K, K)
        P = K @ np.c_[R, t]
        h = np.c_[pts, np.ones(len(pts))] @ P.T
        expected = h[:, :2] / h[:, 2:]
        front = h[:, 2] > 0
        np.testing.assert_allclose(cam.project(pts)[front], expected[front], atol=1e-6)
        np.testing.assert_allclose(cam.project(pts)[front], _cv2_project(cam, pts)[front], atol=1e-6)


def test_image_size_read_from_images_beside(tmp_path):
    K = np.array([[500.0, 0, 40], [0, 500.0, 30], [0, 0, 1]])
    _write_par(tmp_path / "a_par.txt", [("a0.png", K, np.eye(3), np.array([0, 0, 2.0]))])
    cv2.imwrite(str(tmp_path / "a0.png"), np.zeros((61, 81, 3), np.uint8))
    assert load_middlebury_par(tmp_path / "a_par.txt")["a0"].image_size == (81, 61)


def test_missing_image_needs_size(tmp_path):
    K = np.array([[500.0, 0, 40], [0, 500.0, 30], [0, 0, 1]])
    _write_par(tmp_path / "a_par.txt", [("a0.png", K, np.eye(3), np.array([0, 0, 2.0]))])
    with pytest.raises(CalibError, match="a0.png is not beside the file"):
        load_middlebury_par(tmp_path / "a_par.txt")


@pytest.mark.parametrize("text, message", [
    ("2\nx.png " + " ".join(["1"] * 21) + "\n", "line 1 says 2 images but 1 follow"),
    ("1\nx.png 1 2 3\n", "line 2: expected 22 fields"),
    ("one\n", "line 1 must be the number of images"),
    ("1\nx.png " + " ".join(["1"] * 9) + " -1 0 0 0 1 0 0 0 1 0 0 1\n", "det -1"),
])
def test_bad_par_files(tmp_path, text, message):
    par = tmp_path / "bad_par.txt"
    par.write_text(text)
    with pytest.raises(CalibError, match=message) as e:
        load_middlebury_par(par, image_size=(64, 48))
    assert "\n" not in str(e.value) and str(par) in str(e.value)


def test_real_dino_sparse_ring(shared_assets):
    par = shared_assets / "multiview" / "dinoSparseRing" / "dinoSR_par.txt"
    rig = load_middlebury_par(par)
    assert len(rig) == 16 and rig.names[0] == "dinoSR0001"
    # The README's tight bounding box of the dino: its centre projects into every image
    # and the cameras ring the object at about the same distance.
    lo, hi = np.array([-0.061897, -0.018874, -0.057845]), np.array([0.010897, 0.068227, 0.015495])
    centre = (lo + hi) / 2
    dists = []
    for cam in rig.cameras.values():
        assert cam.image_size == (640, 480)
        assert cam.in_image(cam.project(centre[None]))[0]
        np.testing.assert_allclose(cam.project(centre[None]), _cv2_project(cam, centre[None]), atol=1e-6)
        dists.append(np.linalg.norm(cam.center - centre))
    assert np.ptp(dists) < 0.1 * np.mean(dists)
