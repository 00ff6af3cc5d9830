"""Bad sequence folders: each problem is one InputError line naming the file or camera."""

import json
import shutil

import numpy as np
import pytest

import studio.console
from calib.errors import InputError
from studio.sequence import open_sequence
from tests.studio.sequence_helpers import CAMS, WarnRecorder, make_sequence, write_calib, write_png


def one_line_error(*args, **kwargs) -> str:
    with pytest.raises(InputError) as e:
        open_sequence(*args, **kwargs)
    msg = str(e.value)
    assert "\n" not in msg
    return msg


def test_missing_seq_dir(tmp_path):
    assert one_line_error(tmp_path / "nope") == f"{tmp_path / 'nope'}: no such sequence folder"


def test_no_camera_folders(tmp_path):
    (tmp_path / "notes").mkdir()
    write_calib(tmp_path / "calib.json")
    assert one_line_error(tmp_path).startswith(f"{tmp_path}: no camera folders")


def test_missing_calibration_file(tmp_path):
    make_sequence(tmp_path)
    (tmp_path / "calib.json").unlink()
    assert one_line_error(tmp_path).startswith(f"{tmp_path / 'calib.json'}: no such calibration file")


def test_missing_frame_in_one_camera(tmp_path):
    make_sequence(tmp_path)
    (tmp_path / "cam01" / "masks" / "000001.png").unlink()
    msg = one_line_error(tmp_path)
    assert msg == (f"{tmp_path / 'cam01' / 'masks'}: camera 'cam01' is missing frame 000001 "
                   "(1 of 3 mask frames missing)")


def test_missing_frames_against_sequence_json(tmp_path):
    make_sequence(tmp_path, meta={"n_frames": 5})
    assert one_line_error(tmp_path) == ("sequence.json says n_frames is 5 but the cameras have 3 frames "
                                        "(000000-000002)")


def test_frames_need_not_start_at_zero(tmp_path):
    make_sequence(tmp_path, n_frames=3, meta={"n_frames": 2})
    for cam in CAMS:
        (tmp_path / cam / "masks" / "000000.png").unlink()
        (tmp_path / cam / "images" / "000000.png").unlink()
    assert open_sequence(tmp_path).frames == [1, 2]


def test_missing_image_frame(tmp_path):
    make_sequence(tmp_path)
    (tmp_path / "cam02" / "images" / "000000.png").unlink()
    assert "camera 'cam02' is missing frame 000000 (1 of 3 image frames missing)" in one_line_error(tmp_path)


def test_mismatched_size(tmp_path):
    make_sequence(tmp_path)
    bad = tmp_path / "cam00" / "masks" / "000002.png"
    write_png(bad, np.zeros((48, 64), np.uint8))
    msg = one_line_error(tmp_path)
    assert msg.startswith(f"{bad}: frame is 64x48 but camera 'cam00' is 32x24 in {tmp_path / 'calib.json'}")
    assert msg.endswith("calib.json image_size does not match the frames")


def test_mismatched_image_size(tmp_path):
    make_sequence(tmp_path)
    bad = tmp_path / "cam01" / "images" / "000000.png"
    write_png(bad, np.zeros((24, 30, 3), np.uint8))
    assert one_line_error(tmp_path).startswith(f"{bad}: frame is 30x24 but camera 'cam01' is 32x24")


def test_camera_folder_without_calibration(tmp_path):
    make_sequence(tmp_path)
    shutil.copytree(tmp_path / "cam00", tmp_path / "witness")
    msg = one_line_error(tmp_path)
    assert msg == (f"{tmp_path / 'witness'}: camera folder 'witness' has no calibration in "
                   f"{tmp_path / 'calib.json'} (calibrated: cam00, cam01, cam02)")
    assert open_sequence(tmp_path, cameras=["cam00"]).names == ["cam00"]  # not selected: fine


def test_selected_camera_without_calibration_or_folder(tmp_path):
    make_sequence(tmp_path, cams=CAMS)
    write_calib(tmp_path / "calib.json", CAMS + ("cam03",))
    assert one_line_error(tmp_path, cameras=["cam07"]).startswith("camera 'cam07' is not in")
    msg = one_line_error(tmp_path, cameras=["cam03"])
    assert msg == "camera 'cam03' has no folder with masks in the sequence"


def test_corrupt_png(tmp_path):
    make_sequence(tmp_path)
    bad = tmp_path / "cam02" / "masks" / "000001.png"
    bad.write_bytes(b"this is not a png")
    assert one_line_error(tmp_path) == f"{bad}: corrupt or not a PNG file (unreadable header)"


def test_camera_folder_with_images_but_no_masks(tmp_path):
    make_sequence(tmp_path)
    shutil.rmtree(tmp_path / "cam01" / "masks")
    assert one_line_error(tmp_path).startswith(f"{tmp_path / 'cam01'}: camera 'cam01' has no masks")


def test_badly_named_frames(tmp_path):
    make_sequence(tmp_path)
    for p in (tmp_path / "cam00" / "masks").iterdir():
        p.rename(p.with_name(p.name[2:]))  # 0000.png
    assert one_line_error(tmp_path).startswith(f"{tmp_path / 'cam00' / 'masks'}: no frame files")


def test_sequence_json_lists_a_camera_without_folder(tmp_path):
    make_sequence(tmp_path, meta={"cameras": ["cam00", "cam05"]})
    assert one_line_error(tmp_path).startswith("sequence.json lists camera 'cam05'")


@pytest.mark.parametrize("meta, field", [({"fps": -1}, "'fps'"), ({"n_frames": 2.5}, "'n_frames'"),
                                         ({"cameras": "cam00"}, "'cameras'")])
def test_bad_sequence_json(tmp_path, meta, field):
    make_sequence(tmp_path, meta=meta)
    assert one_line_error(tmp_path).startswith(f"{tmp_path / 'sequence.json'}: {field} must be")


def test_sequence_json_not_json(tmp_path):
    make_sequence(tmp_path)
    (tmp_path / "sequence.json").write_text("{fps: 30")
    assert one_line_error(tmp_path).startswith(f"{tmp_path / 'sequence.json'}: not valid JSON")


def test_bad_truth(tmp_path):
    make_sequence(tmp_path, truth=True)
    bad = {"frames": [{"frame": 0, "g": [0, 0], "h": 1}]}
    (tmp_path / "truth" / "subject.json").write_text(json.dumps(bad))
    assert "frames[0] (frame 0) needs a finite g [x, y, z] and h > 0" in one_line_error(tmp_path)


def test_open_reads_headers_not_pixels(tmp_path, monkeypatch):
    """Opening must not decode frames: cv2.imread is never called."""
    import cv2

    make_sequence(tmp_path)
    monkeypatch.setattr(cv2, "imread", lambda *a, **k: pytest.fail("decoded a frame at open time"))
    monkeypatch.setattr(studio.console, "warn", WarnRecorder())
    assert len(open_sequence(tmp_path)) == 3
