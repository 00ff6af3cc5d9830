import cv2
import numpy as np
import pytest

from calib.camera import Camera
from calib.charuco import (WORLD_FROM_BOARD, BoardSpec, calibrate_charuco, calibrate_charuco_folder,
                           detect_board, detector_offset)
from calib.charuco_synth import board_pose, render_board_views
from calib.errors import CalibError

SPEC = BoardSpec()


def _angle_deg(Ra, Rb):
    return np.degrees(np.arccos(np.clip((np.trace(Ra @ Rb.T) - 1) / 2, -1, 1)))


def _true_cameras():
    """Two cameras about 0.6 m from the board, looking down at it from 45 degrees, radial distortion."""
    a = Camera.look_at([0.19, -0.41, 0.41], [0, 0, 0], K=[[700, 0, 322], [0, 705, 238], [0, 0, 1]],
                       dist=[-0.12, 0.05, 0, 0, 0], image_size=(640, 480), name="left")
    b = Camera.look_at([-0.26, -0.34, 0.45], [0, 0, 0], K=[[760, 0, 316], [0, 758, 243], [0, 0, 1]],
                       dist=[-0.08, 0.02, 0, 0, 0], image_size=(640, 480), name="right")
    return {"left": a, "right": b}


# A calibration session: the board flat on the floor (the reference), then held facing the
# cameras (tilted 30 degrees towards them) and turned +-20..30 degrees about both axes.
# (tilt about world x, y in degrees; spin about z in degrees; board centre in metres)
SESSION = [((0, 0), 0, (0, 0, 0)), ((30, 0), 10, (0, 0.02, 0.03)), ((50, 0), -10, (0.01, -0.02, 0.03)),
           ((5, 0), 15, (0.02, 0, 0.02)), ((30, 30), -15, (-0.02, 0, 0.02)), ((30, -30), 30, (0.04, 0.03, 0.05)),
           ((45, 20), -30, (-0.04, -0.03, 0.05)), ((10, -20), 5, (0.03, -0.04, 0.0))]


def _poses():
    names = ["000_floor"] + [f"{i:03d}" for i in range(1, len(SESSION))]
    return {n: board_pose(np.array(c), tilt, spin) for n, (tilt, spin, c) in zip(names, SESSION)}


@pytest.fixture(scope="module")
def synthetic_images():
    poses = _poses()
    cams = _true_cameras()
    images = {n: dict(zip(poses, render_board_views(SPEC, c, poses.values()))) for n, c in cams.items()}
    return cams, poses, images


def test_detector_offset_is_measured():
    assert detector_offset(SPEC) in (0.0, 0.5)


def test_detections_match_the_true_projection(synthetic_images):
    cams, poses, images = synthetic_images
    det = detect_board(images["left"]["003"], SPEC)
    T = poses["003"]
    world = det.board_points @ T[:3, :3].T + T[:3, 3]
    err = cams["left"].project(world) - det.pixels
    assert np.sqrt(np.mean(np.sum(err ** 2, axis=1))) < 0.3


def test_two_camera_rig_recovered(synthetic_images):
    cams, poses, images = synthetic_images
    result = calibrate_charuco(images, SPEC, reference="000_floor", board_on_floor=True)
    assert result.reference == "000_floor" and result.rms < 0.3
    assert all(len(c.detections) == len(SESSION) for c in result.cameras.values())
    # The reference board lies face up on the floor (its centre at the origin): the calibrated
    # world is the true one shifted to the board's corner, with the same axes.
    ref = poses["000_floor"]
    np.testing.assert_allclose(ref[:3, :3], WORLD_FROM_BOARD, atol=1e-12)
    W = np.eye(4)
    W[:3, :3] = WORLD_FROM_BOARD
    true_from_calib_world = ref @ np.linalg.inv(W)
    for name, true_cam in cams.items():
        cam = result.rig[name]
        T = true_cam.cam_from_world @ true_from_calib_world
        true = true_cam.replace(R=T[:3, :3], t=T[:3, 3])
        assert cam.image_size == true.image_size
        assert abs(cam.K[0, 0] / true.K[0, 0] - 1) < 0.01 and abs(cam.K[1, 1] / true.K[1, 1] - 1) < 0.01
        assert _angle_deg(cam.R, true.R) < 0.5
        assert np.linalg.norm(cam.center - true.center) < 0.005
        assert cam.center[2] > 0  # Z up: cameras above the floor board
    assert result.rig.floor is not None and result.rig.floor.normal[2] == 1.0


def test_default_reference_and_folder_layout(tmp_path, synthetic_images):
    _, _, images = synthetic_images
    for cam, views in images.items():
        (tmp_path / cam).mkdir()
        for instant, img in list(views.items())[:6]:
            cv2.imwrite(str(tmp_path / cam / f"{instant}.png"), img)
    result = calibrate_charuco_folder(tmp_path, SPEC)
    assert result.rig.names == ["left", "right"]
    assert result.reference == "000_floor"  # seen by both cameras; ties go to the first name
    assert result.rig.floor is None


def test_errors(tmp_path, synthetic_images):
    _, _, images = synthetic_images
    with pytest.raises(CalibError, match="no such folder"):
        calibrate_charuco_folder(tmp_path / "none")
    with pytest.raises(CalibError, match="no camera folders with images"):
        calibrate_charuco_folder(tmp_path)
    blank = {"left": {f"{i}": np.full((48, 64), 128, np.uint8) for i in range(5)}}
    with pytest.raises(CalibError, match="camera 'left': the board was found in 0 images"):
        calibrate_charuco(blank)
    # Two cameras that never see the board at the same instant cannot be linked.
    split = {"left": dict(list(images["left"].items())[:4]), "right": dict(list(images["right"].items())[4:])}
    with pytest.raises(CalibError, match="share no board view"):
        calibrate_charuco(split, SPEC)
