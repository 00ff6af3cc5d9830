"""Per-camera videos (masks.mp4, images.mp4) as an alternative to PNG folders."""

import shutil

import numpy as np
import pytest

import studio.console
from calib.errors import InputError
from studio.sequence import open_sequence
from studio.sequence.video import VideoFrames
from tests.studio.sequence_helpers import CAMS, WarnRecorder, disc_mask, make_sequence, rgb_frame, write_video


def to_videos(root, cams=CAMS, n_frames=3, fps=25.0):
    """Replace every camera's PNG folders by masks.mp4 and images.mp4."""
    for i, cam in enumerate(cams):
        shutil.rmtree(root / cam / "masks")
        shutil.rmtree(root / cam / "images")
        write_video(root / cam / "masks.mp4", [disc_mask(i, f) for f in range(n_frames)], fps)
        write_video(root / cam / "images.mp4", [rgb_frame(i, f) for f in range(n_frames)], fps)


def test_video_masks_and_images(tmp_path, monkeypatch):
    rec = WarnRecorder()
    monkeypatch.setattr(studio.console, "warn", rec)
    make_sequence(tmp_path)
    to_videos(tmp_path)
    seq = open_sequence(tmp_path)
    assert seq.frames == [0, 1, 2] and seq.fps == 25.0
    assert seq.mask_source("cam00") == "mp4" and seq.image_source("cam00") == "mp4"
    for i, cam in enumerate(CAMS):
        for f in (0, 2, 1, 1, 0):  # forward, back and repeated reads
            np.testing.assert_array_equal(seq.mask(cam, f), disc_mask(i, f) > 0)
            img = seq.image(cam, f)
            assert img.shape == (24, 32, 3) and img.dtype == np.uint8
            assert np.abs(img.astype(int) - rgb_frame(i, f)).mean() < 12  # lossy codec
    assert rec.messages == []  # codec grey edges are thresholded without a warning


def test_video_with_fewer_frames_names_the_camera(tmp_path):
    make_sequence(tmp_path)
    shutil.rmtree(tmp_path / "cam01" / "masks")
    write_video(tmp_path / "cam01" / "masks.mp4", [disc_mask(1, f) for f in range(2)])
    with pytest.raises(InputError) as e:
        open_sequence(tmp_path)
    assert str(e.value) == (f"{tmp_path / 'cam01' / 'masks.mp4'}: camera 'cam01' is missing frame 000002 "
                            "(1 of 3 mask frames missing)")


def test_video_size_mismatch(tmp_path):
    make_sequence(tmp_path)
    shutil.rmtree(tmp_path / "cam02" / "images")
    write_video(tmp_path / "cam02" / "images.mp4", [np.zeros((48, 64, 3), np.uint8)] * 3)
    with pytest.raises(InputError, match="images.mp4: frame is 64x48 but camera 'cam02' is 32x24 .*"
                                         "calib.json image_size does not match the frames"):
        open_sequence(tmp_path)


def test_corrupt_video(tmp_path):
    bad = tmp_path / "masks.mp4"
    bad.write_bytes(b"\x00" * 100)
    with pytest.raises(InputError) as e:
        VideoFrames(bad)
    assert str(e.value).startswith(f"{bad}: corrupt or unreadable video")


def test_png_folder_is_preferred_over_video(tmp_path):
    make_sequence(tmp_path)
    write_video(tmp_path / "cam00" / "masks.mp4", [np.zeros((24, 32), np.uint8)] * 3)
    seq = open_sequence(tmp_path)
    assert seq.mask_source("cam00") == "png"
    np.testing.assert_array_equal(seq.mask("cam00", 1), disc_mask(0, 1) > 0)



def test_a_video_sequence_pickles_with_its_own_decoder(tmp_path):
    """A Dask worker's unpickled copy decodes the same frames as the parent, whose decoder stays
    where it was; a forked child cannot decode (OpenCV hangs), so forking is ruled out."""
    import pickle

    make_sequence(tmp_path)
    to_videos(tmp_path)
    seq = open_sequence(tmp_path)
    np.testing.assert_array_equal(seq.mask("cam00", 1), disc_mask(0, 1) > 0)  # the decoder is open now
    copy = pickle.loads(pickle.dumps(seq))
    np.testing.assert_array_equal(copy.mask("cam00", 2), disc_mask(0, 2) > 0)
    np.testing.assert_array_equal(copy.mask("cam00", 0), disc_mask(0, 0) > 0)
    np.testing.assert_array_equal(seq.mask("cam00", 2), disc_mask(0, 2) > 0)
    assert not seq.forks_safely(CAMS) and open_sequence(make_sequence(tmp_path / "png")).forks_safely(CAMS)
