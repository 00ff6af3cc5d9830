import cv2
import numpy as np
import pytest

from calib.errors import CalibError
from calib.importers.opencv_yml import load_opencv_yml


def _cams(rng):
    cams = {}
    for i, name in enumerate(["01", "02", "side"]):
        rvec = rng.normal(scale=0.5, size=(3, 1))
        t = rng.normal(size=(3, 1)) + [[0], [0], [5]]
        K = np.array([[900.0 + 20 * i, 0, 640 - i], [0, 905.0, 360 + i], [0, 0, 1]])
        dist = np.array([[-0.1, 0.02, 0.001, -0.0005, 0.003]])
        cams[name] = (K, dist, rvec, t)
    return cams


def _write(tmp_path, cams, rot_key="R", sizes=True, drop=None):
    fi = cv2.FileStorage(str(tmp_path / "intri.yml"), cv2.FILE_STORAGE_WRITE)
    fe = cv2.FileStorage(str(tmp_path / "extri.yml"), cv2.FILE_STORAGE_WRITE)
    fi.write("names", list(cams))
    fe.write("names", list(cams))
    for name, (K, dist, rvec, t) in cams.items():
        entries = [(fi, f"K_{name}", K), (fi, f"dist_{name}", dist), (fe, f"T_{name}", t)]
        if rot_key == "R":
            entries.append((fe, f"R_{name}", rvec))
        else:
            entries += [(fe, f"Rot_{name}", cv2.Rodrigues(rvec)[0]), (fe, f"R_{name}", np.zeros((3, 1)))]
        for fs, key, value in entries:
            if key != drop:
                fs.write(key, value)
        if sizes:
            fi.write(f"H_{name}", 720)
            fi.write(f"W_{name}", 1280)
    fi.release()
    fe.release()
    return tmp_path / "intri.yml", tmp_path / "extri.yml"


@pytest.mark.parametrize("rot_key", ["R", "Rot"])
def test_matches_cv2_project_points(tmp_path, rot_key):
    rng = np.random.default_rng(2)
    cams = _cams(rng)
    rig = load_opencv_yml(*_write(tmp_path, cams, rot_key))
    assert rig.names == ["01", "02", "side"]
    pts = rng.uniform(-1, 1, size=(60, 3))
    for name, (K, dist, rvec, t) in cams.items():
        cam = rig[name]
        assert cam.image_size == (1280, 720)
        expected, _ = cv2.projectPoints(pts, rvec, t, K, dist)
        np.testing.assert_allclose(cam.project(pts), expected.reshape(-1, 2), atol=1e-6)


def test_image_size_flag(tmp_path):
    intri, extri = _write(tmp_path, _cams(np.random.default_rng(3)), sizes=False)
    with pytest.raises(CalibError, match=r"camera '01' has no W_01/H_01; pass the image size"):
        load_opencv_yml(intri, extri)
    rig = load_opencv_yml(intri, extri, image_size=(640, 360))
    assert {c.image_size for c in rig.cameras.values()} == {(640, 360)}


@pytest.mark.parametrize("drop, field", [("K_02", "K_02"), ("T_side", "T_side"), ("R_01", "R_01")])
def test_missing_key_names_file_and_key(tmp_path, drop, field):
    intri, extri = _write(tmp_path, _cams(np.random.default_rng(4)), drop=drop)
    with pytest.raises(CalibError, match=f"missing the key '{field}'") as e:
        load_opencv_yml(intri, extri)
    assert "\n" not in str(e.value) and ("intri.yml" in str(e.value) or "extri.yml" in str(e.value))


def test_bad_files(tmp_path):
    with pytest.raises(CalibError, match="no such OpenCV calibration file"):
        load_opencv_yml(tmp_path / "a.yml", tmp_path / "b.yml")
    (tmp_path / "a.yml").write_text("%YAML:1.0\n---\nnames: [ unclosed\n")
    with pytest.raises(CalibError, match="a.yml"):
        load_opencv_yml(tmp_path / "a.yml", tmp_path / "a.yml")
    (tmp_path / "b.yml").write_text("%YAML:1.0\n---\nfoo: 1\n")
    with pytest.raises(CalibError, match="missing the camera list 'names'"):
        load_opencv_yml(tmp_path / "b.yml", tmp_path / "b.yml")
