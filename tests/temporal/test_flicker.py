import numpy as np
import pytest

from temporal.flicker import excess_flicker, flicker, temporal_error


def _disc(cx, r=5, n=32):
    y, x = np.mgrid[:n, :n]
    return (x - cx) ** 2 + (y - 16) ** 2 <= r * r


def test_static_sequence_has_no_flicker():
    masks = np.stack([_disc(16)] * 4)
    assert np.all(flicker(masks) == 0)


def test_flicker_is_one_minus_iou():
    a, b = _disc(14), _disc(18)
    expected = 1 - (a & b).sum() / (a | b).sum()
    assert flicker(np.stack([a, b]))[0] == pytest.approx(expected)


def test_true_motion_is_not_counted_as_excess():
    moving = np.stack([_disc(10 + 2 * t) for t in range(5)])
    assert np.allclose(excess_flicker(moving, moving), 0)
    jitter = moving.copy()
    jitter[2] = _disc(20)
    assert excess_flicker(jitter, moving).max() > 0.3


def test_an_empty_pair_has_no_flicker_value():
    masks = np.zeros((3, 8, 8), bool)
    masks[2, 2:4, 2:4] = True
    out = flicker(masks)  # frames 0-1 both empty: NaN, not 0; frames 1-2: empty vs a square
    assert out.shape == (2,) and np.isnan(out[0]) and out[1] == 1.0


def test_temporal_error_counts_only_the_unexplained_change():
    moving = np.stack([_disc(10 + 2 * t) for t in range(5)])
    assert np.all(temporal_error(moving, moving) == 0)  # identical change
    extra = moving.copy()
    extra[:, 28:, 28:] = True  # a spurious part that never changes adds no error
    assert np.all(temporal_error(extra, moving) == 0)
    static = np.stack([_disc(14)] * 5)
    err = temporal_error(static, moving)  # the prediction stands still while the reference moves
    a, b = moving[1], moving[0]
    assert err.shape == (4,) and np.all(err > 0)
    assert err[0] == pytest.approx((a ^ b).sum() / (static[1] | a).sum())


def test_temporal_error_is_nan_on_an_empty_union():
    m = np.zeros((3, 8, 8), bool)
    m[0, 2:4, 2:4] = True
    out = temporal_error(m, m.copy())
    assert np.all(np.isnan(out))
