"""The sequence loader on tiny generated folders: round trips, lazy checks and warnings."""

import cv2
import numpy as np
import pytest

import studio.console
from calib.errors import InputError
from studio.sequence import open_sequence
from tests.studio.sequence_helpers import (CAMS, SIZE, WarnRecorder, disc_mask, make_sequence,
                                           rgb_frame, write_png)


@pytest.fixture
def warnings(monkeypatch):
    rec = WarnRecorder()
    monkeypatch.setattr(studio.console, "warn", rec)
    return rec


def test_good_sequence_round_trips_masks_and_images(tmp_path, warnings):
    seq = open_sequence(make_sequence(tmp_path, meta={"fps": 24, "n_frames": 3}))
    assert seq.names == list(CAMS)
    assert seq.frames == [0, 1, 2]
    assert seq.fps == 24.0
    assert seq.truth is None
    for i, cam in enumerate(CAMS):
        assert seq.has_images(cam) and seq.mask_source(cam) == "png" and seq.image_source(cam) == "png"
        assert seq.camera(cam).image_size == SIZE
        for f in seq.frames:
            m = seq.mask(cam, f)
            assert m.dtype == bool and m.shape == (SIZE[1], SIZE[0])
            np.testing.assert_array_equal(m, disc_mask(i, f) > 0)
            np.testing.assert_array_equal(seq.image(cam, f), rgb_frame(i, f))
    assert set(seq.masks(1)) == set(CAMS)
    assert seq.valid_frames == [0, 1, 2] and seq.empty == {}
    assert warnings.messages == []


def test_default_fps_and_no_images(tmp_path):
    seq = open_sequence(make_sequence(tmp_path, images=False))
    assert seq.fps == 30.0
    assert not seq.has_images("cam01") and seq.image("cam01", 0) is None


def test_select_the_monocular_camera(tmp_path):
    seq = open_sequence(make_sequence(tmp_path))
    mono = seq.select("cam01")
    assert mono.names == ["cam01"] and list(mono.masks(0)) == ["cam01"]
    assert open_sequence(tmp_path, cameras=["cam02", "cam00"]).names == ["cam00", "cam02"]
    with pytest.raises(InputError, match="camera 'cam09' is not in the sequence"):
        seq.camera("cam09")


def test_calib_elsewhere(tmp_path):
    make_sequence(tmp_path / "seq")
    (tmp_path / "seq" / "calib.json").rename(tmp_path / "rig.json")
    seq = open_sequence(tmp_path / "seq", tmp_path / "rig.json")
    assert seq.calib_path == tmp_path / "rig.json" and len(seq.rig) == 3


def test_calibrated_camera_without_folder_is_reported_and_ignored(tmp_path, warnings):
    make_sequence(tmp_path, cams=CAMS)
    for p in sorted((tmp_path / "cam02").rglob("*"), reverse=True):
        p.unlink() if p.is_file() else p.rmdir()
    (tmp_path / "cam02").rmdir()
    seq = open_sequence(tmp_path)
    assert seq.names == ["cam00", "cam01"]
    assert warnings.messages == ["calibrated cameras without a folder in the sequence, ignored: cam02"]


def test_non_binary_masks_are_thresholded_with_one_warning(tmp_path, warnings):
    make_sequence(tmp_path)
    for i, cam in enumerate(CAMS):
        for f in range(3):
            soft = cv2.GaussianBlur(disc_mask(i, f), (5, 5), 1.5)
            write_png(tmp_path / cam / "masks" / f"{f:06d}.png", soft)
    seq = open_sequence(tmp_path)
    for i, cam in enumerate(CAMS):
        for f in seq.frames:
            soft = cv2.GaussianBlur(disc_mask(i, f), (5, 5), 1.5)
            np.testing.assert_array_equal(seq.mask(cam, f), soft > 127)
    assert len(warnings.messages) == 1
    assert "not binary; thresholding masks at 127" in warnings.messages[0]
    assert "cam00/masks/000000.png" in warnings.messages[0]


def test_zero_one_and_rgba_masks_are_binary(tmp_path, warnings):
    make_sequence(tmp_path)
    write_png(tmp_path / "cam00" / "masks" / "000000.png", (disc_mask(0, 0) > 0).astype(np.uint8))
    rgba = np.zeros((SIZE[1], SIZE[0], 4), np.uint8)
    rgba[..., :3] = 90
    rgba[..., 3] = disc_mask(1, 0)
    assert cv2.imwrite(str(tmp_path / "cam01" / "masks" / "000000.png"), rgba)
    seq = open_sequence(tmp_path)
    np.testing.assert_array_equal(seq.mask("cam00", 0), disc_mask(0, 0) > 0)
    np.testing.assert_array_equal(seq.mask("cam01", 0), disc_mask(1, 0) > 0)
    assert warnings.messages == []


def test_empty_frame_is_reported_and_skipped(tmp_path, warnings):
    make_sequence(tmp_path)
    blank = np.zeros((SIZE[1], SIZE[0]), np.uint8)
    write_png(tmp_path / "cam01" / "masks" / "000001.png", blank)
    write_png(tmp_path / "cam02" / "masks" / "000001.png", blank)
    seq = open_sequence(tmp_path)
    assert not seq.mask("cam01", 1).any()  # loading an empty mask is not an error
    assert seq.empty == {1: ["cam01", "cam02"]}
    assert seq.valid_frames == [0, 2]
    assert [f for f, _ in seq.iter_masks()] == [0, 2]
    assert warnings.messages == ["1 frame has an empty mask, skipped: 000001 (cam01, cam02)"]
    assert seq.select("cam00").valid_frames == [0, 1, 2]


def test_iter_masks_skips_empty_frames_in_one_pass(tmp_path, warnings):
    make_sequence(tmp_path)
    write_png(tmp_path / "cam00" / "masks" / "000002.png", np.zeros((SIZE[1], SIZE[0]), np.uint8))
    seq = open_sequence(tmp_path)
    got = list(seq.iter_masks())
    assert [f for f, _ in got] == [0, 1]
    np.testing.assert_array_equal(got[1][1]["cam02"], disc_mask(2, 1) > 0)
    assert warnings.messages == ["1 frame has an empty mask, skipped: 000002 (cam00)"]


def test_truncated_png_fails_on_load_naming_the_file(tmp_path):
    make_sequence(tmp_path)
    path = tmp_path / "cam01" / "masks" / "000002.png"
    path.write_bytes(path.read_bytes()[:40])  # header intact, pixels gone
    seq = open_sequence(tmp_path)
    with pytest.raises(InputError) as e:
        seq.mask("cam01", 2)
    assert str(e.value) == f"{path}: corrupt or unreadable image"


def test_frame_not_in_sequence(tmp_path):
    seq = open_sequence(make_sequence(tmp_path))
    with pytest.raises(InputError, match="no frame 7 \\(frames 0-2\\)"):
        seq.mask("cam00", 7)


def test_jpg_images(tmp_path):
    make_sequence(tmp_path, images=False)
    for i, cam in enumerate(CAMS):
        for f in range(3):
            path = tmp_path / cam / "images" / f"{f:06d}.jpg"
            path.parent.mkdir(parents=True, exist_ok=True)
            assert cv2.imwrite(str(path), rgb_frame(i, f)[:, :, ::-1], [cv2.IMWRITE_JPEG_QUALITY, 95])
    seq = open_sequence(tmp_path)
    assert seq.image_source("cam01") == "jpg"
    assert np.abs(seq.image("cam01", 2).astype(int) - rgb_frame(1, 2)).mean() < 8
