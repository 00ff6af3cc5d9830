import cv2
import numpy as np
import pytest

from calib.errors import CalibError
from calib.importers.colmap import SUPPORTED_MODELS, load_colmap

pycolmap = pytest.importorskip("pycolmap")

PARAMS = {  # small distortion so every point stays in the model's valid range
    "SIMPLE_PINHOLE": [520.0, 320.5, 240.5],
    "PINHOLE": [520.0, 530.0, 318.0, 243.0],
    "SIMPLE_RADIAL": [520.0, 320.5, 240.5, -0.05],
    "RADIAL": [520.0, 320.5, 240.5, -0.05, 0.01],
    "OPENCV": [520.0, 530.0, 318.0, 243.0, -0.05, 0.01, 0.001, -0.002],
    "FULL_OPENCV": [520.0, 530.0, 318.0, 243.0, -0.05, 0.01, 0.001, -0.002, 0.001, 0.01, 0.002, 0.0005],
}


def _look_at_pose(center):
    z = -np.asarray(center, float) / np.linalg.norm(center)
    x = np.cross(z, [0, 0, 1.0])
    x /= np.linalg.norm(x)
    R = np.stack([x, np.cross(z, x), z])
    return R, -R @ center


def _write_model(path, binary: bool):
    rec = pycolmap.Reconstruction()
    poses = {}
    for i, model in enumerate(SUPPORTED_MODELS, start=1):
        cam = pycolmap.Camera.create_from_model_name(i, model, 500.0, 640, 480)
        cam.params = PARAMS[model]
        rec.add_camera_with_trivial_rig(cam)
        angle = 2 * np.pi * i / len(SUPPORTED_MODELS)
        R, t = _look_at_pose(np.array([3 * np.cos(angle), 3 * np.sin(angle), 1.5]))
        image = pycolmap.Image(name=f"cam{i}/frame.png", camera_id=i, image_id=i)
        rec.add_image_with_trivial_frame(image, pycolmap.Rigid3d(np.c_[R, t]))
        poses[i] = (R, t)
    path.mkdir()
    (rec.write_binary if binary else rec.write_text)(str(path))
    return rec


@pytest.mark.parametrize("binary", [True, False])
def test_colmap_models_match_pycolmap_and_cv2(tmp_path, binary):
    rec = _write_model(tmp_path / "sparse", binary)
    rig = load_colmap(tmp_path / "sparse")
    # Stems collide ("frame"), so the names keep the folder.
    assert rig.names == [f"cam{i}_frame" for i in range(1, len(SUPPORTED_MODELS) + 1)]
    pts = np.random.default_rng(1).uniform(-0.5, 0.5, size=(40, 3))
    for image in rec.images.values():
        cam = rig[image.name.replace("/frame.png", "_frame")]
        col = rec.cameras[image.camera_id]
        assert cam.image_size == (640, 480)
        pose = image.cam_from_world()
        pc = pts @ pose.rotation.matrix().T + pose.translation
        expected = col.img_from_cam(pc) - 0.5  # COLMAP's pixel centre is at 0.5
        np.testing.assert_allclose(cam.project(pts), expected, atol=1e-6)
        rvec, _ = cv2.Rodrigues(cam.R)
        uv, _ = cv2.projectPoints(pts, rvec, cam.t, cam.K, cam.dist)
        np.testing.assert_allclose(cam.project(pts), uv.reshape(-1, 2), atol=1e-6)


def one_camera_model(folder, model: str, binary: bool = False):
    """A COLMAP model in ``folder`` with one 64x48 camera of ``model`` (f = 500) and one image 'a.png'."""
    rec = pycolmap.Reconstruction()
    rec.add_camera_with_trivial_rig(pycolmap.Camera.create_from_model_name(1, model, 500.0, 64, 48))
    rec.add_image_with_trivial_frame(pycolmap.Image(name="a.png", camera_id=1, image_id=1),
                                     pycolmap.Rigid3d(np.c_[np.eye(3), [0, 0, 1.0]]))
    folder.mkdir()
    (rec.write_binary if binary else rec.write_text)(str(folder))
    return folder


def test_unsupported_model_is_one_line_error(tmp_path):
    one_camera_model(tmp_path / "m", "OPENCV_FISHEYE")
    with pytest.raises(CalibError, match="OPENCV_FISHEYE is not supported") as e:
        load_colmap(tmp_path / "m")
    assert "'a.png'" in str(e.value) and "\n" not in str(e.value)


def test_not_a_model(tmp_path):
    with pytest.raises(CalibError, match="not a COLMAP model"):
        load_colmap(tmp_path)
    with pytest.raises(CalibError, match="no such COLMAP model folder"):
        load_colmap(tmp_path / "nope")
    (tmp_path / "cameras.txt").write_text("garbage line\n")
    (tmp_path / "images.txt").write_text("")
    with pytest.raises(CalibError, match="cannot read the COLMAP model"):
        load_colmap(tmp_path)


def test_colmap_image_centre_is_our_image_centre(tmp_path):
    """COLMAP's default principal point is (W/2, H/2) (pixel centres at +0.5); ours is ((W-1)/2, (H-1)/2)."""
    one_camera_model(tmp_path / "m", "PINHOLE", binary=True)
    cam = load_colmap(tmp_path / "m")["a"]
    assert (cam.K[0, 2], cam.K[1, 2]) == (31.5, 23.5)
