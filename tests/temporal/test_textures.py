"""Canonical-texture smoothing (temporal/textures.py): the plane homography between two
frames' shadow planes, flicker reduction on a static shape, and lag on a moving disc."""

import cv2
import numpy as np
import pytest
import trimesh

from calib.errors import InputError
from calib.virtual import CanonicalFrame
from recon.shadow import canonical_shadow
from reports.metrics import iou
from temporal.flicker import flicker
from temporal.textures import SMOOTHERS, parse_temporal, plane_homography, smooth, warp_to

N, T = 64, 10
LIGHT = np.array([2.5, -3.0, 4.0])
SMOOTHED = ["ema", "ema:offline=true", "median", "flow", "flow:method=farneback"]


def _ball():
    m = trimesh.creation.icosphere(subdivisions=3, radius=0.45)
    return m.vertices * [1.0, 1.0, 1.4] + [0.1, 0.2, 0.85], m.faces


def _disc(cx, cy=32.0, r=14.0):
    y, x = np.mgrid[:N, :N]
    return ((x - cx) ** 2 + (y - cy) ** 2 <= r * r).astype(np.float32)


def test_opencv_warps_with_pixel_centres_at_integers():
    src = np.random.default_rng(0).random((16, 16)).astype(np.float32)
    dst = cv2.warpPerspective(src, np.diag([2.0, 2.0, 1.0]), (32, 32), flags=cv2.INTER_LINEAR)
    k = np.arange(15)
    assert np.allclose(dst[2 * k[:, None], 2 * k], src[k[:, None], k], atol=1e-4)


def test_the_homography_maps_plane_points_and_the_shadow():
    a = CanonicalFrame(np.array([0.0, 0.0, 0.0]), 1.7, n=128)  # at N = 64 the texel edges alone cost 0.03
    b = CanonicalFrame(np.array([0.3, -0.2, 0.0]), 1.5, n=128)
    X = np.array([[0.2, 0.1, 1.0], [-0.3, 0.4, 0.5]])
    H = plane_homography(a, b, LIGHT)
    pa, pb = a.camera(LIGHT).project(X), b.camera(LIGHT).project(X)
    q = (H @ np.c_[pa, np.ones(2)].T).T
    assert np.allclose(q[:, :2] / q[:, 2:], pb, atol=1e-9)
    assert np.allclose(plane_homography(a, a, LIGHT), np.eye(3), atol=1e-12)
    v, f = _ball()
    sa, sb = canonical_shadow(v, f, a, LIGHT), canonical_shadow(v, f, b, LIGHT)
    assert not (sa[[0, -1]].any() or sa[:, [0, -1]].any())  # the shadow is inside the texture
    assert iou(warp_to(sa, a, b, LIGHT), sb) > 0.98  # measured 0.990
    assert iou(sa.astype(float), sb) < 0.9  # the planes really differ


def _flickering(frames):
    """(T, N, N) float: the shadow of a static ball on each frame's plane plus pixel noise."""
    v, f = _ball()
    clean = np.stack([canonical_shadow(v, f, fr, LIGHT) for fr in frames]).astype(np.float32)
    noise = np.random.default_rng(1).normal(0, 0.35, clean.shape)
    return clean, np.clip(clean + noise, 0, 1).astype(np.float32)


@pytest.mark.parametrize("spec", SMOOTHED)
def test_each_smoother_cuts_flicker_of_a_static_shape(spec):
    frames = [CanonicalFrame(np.zeros(3), 1.7, n=N)] * T
    clean, noisy = _flickering(frames)
    before = np.nanmean(flicker(noisy >= 0.5))
    after = np.nanmean(flicker(smooth(noisy, frames, LIGHT, spec) >= 0.5))
    assert after < 0.5 * before, (before, after)  # measured 0.49 -> ema 0.16, median 0.06, flow 0.11


@pytest.mark.parametrize("spec", SMOOTHED)
def test_smoothers_warp_neighbours_onto_each_frames_plane(spec):
    rng = np.random.default_rng(2)
    frames = [CanonicalFrame(np.r_[rng.uniform(-0.15, 0.15, 2), 0.0], rng.uniform(1.6, 1.8), n=N)
              for _ in range(T)]
    clean, noisy = _flickering(frames)
    score = np.mean(iou(smooth(noisy, frames, LIGHT, spec), clean))
    assert score > np.mean(iou(noisy, clean)) + 0.15  # measured 0.67 -> ema 0.88, median 0.97, flow 0.92
    if not spec.startswith("flow"):  # without the plane warp (flow makes up for it by itself)
        assert score > np.mean(iou(smooth(noisy, [frames[0]] * T, LIGHT, spec), clean)) + 0.03


def test_flow_follows_a_moving_disc_and_the_others_lag():
    frames = [CanonicalFrame(np.zeros(3), 1.7, n=N)] * T
    truth = np.stack([_disc(14 + 4 * t) for t in range(T)])
    score = {s: float(np.mean(iou(smooth(truth, frames, LIGHT, s), truth > 0)))
             for s in ["none", "flow", "ema", "median"]}
    assert score["flow"] >= score["none"] - 0.01  # measured 1.000
    assert score["ema"] < score["flow"] - 0.03 and score["median"] < score["flow"] - 0.03  # 0.91, 0.90


def test_parse_temporal():
    assert parse_temporal("none") == ("none", {})
    assert parse_temporal("flow:window=5,sigma=1.5") == ("flow", {"window": 5, "sigma": 1.5})
    assert parse_temporal("ema:alpha=0.3,offline=true") == ("ema", {"alpha": 0.3, "offline": True})
    assert set(SMOOTHERS) == {"none", "ema", "median", "flow"}
    for bad, msg in [("kalman", "unknown method"), ("flow:radius=3", "no parameter"),
                     ("median:window=2.5", "not a int"), ("none:x=1", "no parameter"),
                     ("flow:window", "no parameter")]:
        with pytest.raises(InputError, match=msg):
            parse_temporal(bad)
    with pytest.raises(InputError, match="unknown method 'lk'"):
        smooth(np.zeros((2, 8, 8)), [CanonicalFrame(np.zeros(3), 1.7, n=8)] * 2, LIGHT, "flow:method=lk")
