"""The root track (temporal/root_track.py) on analytic walks: a line at constant speed,
foot-switch jumps across it, a 50 cm outlier and missing frames."""

import numpy as np
import pytest

from calib.errors import InputError
from temporal.root_track import body_centre_track, fill_missing, root_track, smooth_track

FPS, F = 30.0, 90
METHODS = ["savgol", "one_euro"]


def _walk():
    """(F, 3) world: 1.2 m/s along x, 0.3 m/s along y, on the floor; and the unit across it."""
    t = np.arange(F) / FPS
    line = np.stack([1.2 * t - 1.0, 0.3 * t, 0 * t], axis=1)
    d = np.array([1.2, 0.3, 0.0]) / np.hypot(1.2, 0.3)
    return line, np.array([-d[1], d[0], 0.0])


def _feet(line, across):
    """The lowest pixel switches feet every 2 frames: +-15 cm across the walk; one 50 cm outlier."""
    sign = np.where(np.arange(F) // 2 % 2, 1.0, -1.0)
    g = line + 0.15 * sign[:, None] * across
    g[40] += [0.5, 0.0, 0.0]
    return g


def _rms(a, b):
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1))))


@pytest.mark.parametrize("method", METHODS)
def test_a_constant_speed_line_passes_unchanged(method):
    line, _ = _walk()
    h = np.full(F, 1.75)
    g, hs = root_track(line, h, FPS, method)
    assert g.shape == (F, 3) and hs.shape == (F,)
    assert np.abs(g - line).max() < 1e-3 and np.abs(hs - 1.75).max() < 1e-3


@pytest.mark.parametrize("method", METHODS)
def test_foot_switches_and_an_outlier_are_smoothed_away(method):
    line, across = _walk()
    g = _feet(line, across)
    assert _rms(g, line) > 0.15  # the input: 15 cm jitter plus the outlier
    smooth = smooth_track(g, FPS, method)
    assert _rms(smooth, line) < 0.03  # measured: savgol 1.5 cm, one_euro 1.7 cm
    assert np.linalg.norm(smooth[40] - line[40]) < 0.05  # the outlier left no bump


def test_missing_frames_too():
    line, across = _walk()
    g = _feet(line, across)
    g[[10, 11, 60]] = np.nan
    g_s, h_s = root_track(g, np.full(F, 1.75), FPS, "savgol")
    assert np.all(np.isfinite(g_s)) and _rms(g_s, line) < 0.03  # measured 2.4 cm


@pytest.mark.parametrize("method", METHODS)
def test_nan_frames_are_filled_by_interpolation(method):
    line, _ = _walk()
    g = line.copy()
    g[[3, 20, 21, 22, 86]] = np.nan
    h = np.linspace(1.7, 1.8, F)
    h[[5, 50]] = np.nan
    g_s, h_s = root_track(g, h, FPS, method)
    assert np.abs(g_s - line).max() < 1e-3
    assert np.abs(h_s - np.linspace(1.7, 1.8, F)).max() < 2e-3
    assert np.allclose(fill_missing(g)[21], line[21])


def test_the_body_centre_track_is_the_same_smoothing():
    line, across = _walk()
    g = _feet(line, across)
    a = body_centre_track(g, np.full(F, 1.7), FPS, window_s=0.5)
    b = root_track(g, np.full(F, 1.7), FPS, window_s=0.5)
    assert np.allclose(a[0], b[0]) and np.allclose(a[1], b[1])


def test_bad_input_is_one_line():
    with pytest.raises(InputError, match="unknown method"):
        smooth_track(np.zeros((5, 3)), FPS, "kalman")
    with pytest.raises(InputError, match="all 4 frames are missing"):
        fill_missing(np.full((4, 3), np.nan))
    with pytest.raises(InputError, match="heights"):
        root_track(np.zeros((5, 3)), np.zeros(4), FPS)
