import numpy as np
import pytest

from reports.overlay import OVERLAY_COLOURS, error_overlay
from reports.video import as_rgb, panel_strip, video_frame_count, video_info, write_video


def _frames(n, h, w):
    rng = np.random.default_rng(0)
    return [rng.integers(0, 256, (h, w, 3), dtype=np.uint8) for _ in range(n)]


def test_a_5_frame_video_has_5_h264_yuv420p_frames(tmp_path):
    path = write_video(tmp_path / "v" / "a.mp4", _frames(5, 48, 64), fps=10)
    assert video_frame_count(path) == 5
    info = video_info(path)
    assert info["codec"] == "h264"
    assert info["pix_fmt"].startswith("yuv420p")
    assert tuple(info["size"]) == (64, 48)
    assert info["fps"] == pytest.approx(10)
    assert sorted(p.name for p in path.parent.iterdir()) == ["a.mp4"]  # no temporary file left


def test_odd_sizes_are_padded_to_even_not_resized(tmp_path):
    frames = [np.full((47, 63, 3), 200, np.uint8)] * 3
    path = write_video(tmp_path / "odd.mp4", frames, fps=5)
    assert tuple(video_info(path)["size"]) == (64, 48)
    assert video_frame_count(path) == 3
    import imageio_ffmpeg

    gen = imageio_ffmpeg.read_frames(str(path))
    meta = next(gen)
    first = np.frombuffer(next(gen), np.uint8).reshape(meta["size"][1], meta["size"][0], 3)
    gen.close()
    assert abs(int(first[20, 30, 0]) - 200) < 10  # the picture stays where it was
    assert first[47, 63].max() < 40 and first[20, 63].max() < 60  # the padding is black


def test_gray_bool_and_float_frames_and_progress(tmp_path):
    seen = []
    frames = [np.zeros((16, 16), bool), np.ones((16, 16), np.float32), np.full((16, 16, 1), 7, np.uint8)]
    write_video(tmp_path / "g.mp4", frames, fps=4, progress=seen.append)
    assert seen == [0, 1, 2] and video_frame_count(tmp_path / "g.mp4") == 3


def test_a_failed_write_leaves_nothing(tmp_path):
    frames = [np.zeros((16, 16, 3), np.uint8), np.zeros((18, 16, 3), np.uint8)]
    with pytest.raises(ValueError, match="frame 1"):
        write_video(tmp_path / "bad.mp4", frames)
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(ValueError, match="no frames"):
        write_video(tmp_path / "none.mp4", [])


def test_as_rgb():
    assert as_rgb(np.array([[True, False]])).tolist() == [[[255] * 3, [0] * 3]]
    assert as_rgb(np.array([[0.5]]))[0, 0, 0] == 128
    assert as_rgb(np.zeros((2, 2, 4), np.uint8)).shape == (2, 2, 3)
    with pytest.raises(ValueError):
        as_rgb(np.zeros((2, 2, 2)))


def test_panel_strip_lays_out_labelled_panels():
    a = np.zeros((48, 64), bool)
    b = np.ones((24, 32, 3), np.float32)  # resized to the tallest panel
    strip = panel_strip([a, b], ["hull", "cnn"], ["IoU 0.91", None], corner="frame 12", gap=2)
    bar = strip.shape[0] - 48
    assert strip.dtype == np.uint8 and strip.shape[1] == 64 + 2 + 64 and 10 <= bar <= 16
    assert strip[bar:, 66:].min() == 255  # panel b, white, under its bar
    assert (strip[:bar, :64] > 128).any()  # the label is drawn in the bar
    assert strip[bar:bar + 20, :64].max() == 0  # panel a is untouched away from the corner text
    corner = strip[-12:, :64].astype(int)
    assert ((corner[..., 0] > 150) & (corner[..., 1] > 150) & (corner[..., 2] < 100)).any()  # yellow frame number
    with pytest.raises(ValueError):
        panel_strip([a, b], ["one"])


def test_error_overlay_colours():
    pred = np.array([[1.0, 1.0], [0.0, 0.2]])
    ref = np.array([[True, False], [True, False]])
    img = error_overlay(pred, ref)
    assert img.shape == (2, 2, 3) and img.dtype == np.uint8
    assert tuple(img[0, 0]) == OVERLAY_COLOURS["both"] == (255, 255, 255)
    assert tuple(img[0, 1]) == OVERLAY_COLOURS["spurious"] == (0, 255, 255)  # cyan: prediction only
    assert tuple(img[1, 0]) == OVERLAY_COLOURS["missed"] == (255, 0, 0)  # red: reference only
    assert tuple(img[1, 1]) == OVERLAY_COLOURS["neither"] == (0, 0, 0)
    assert error_overlay(np.stack([pred] * 3), np.stack([ref] * 3)).shape == (3, 2, 2, 3)
    with pytest.raises(ValueError):
        error_overlay(pred, ref[:1])
