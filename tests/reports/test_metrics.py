import numpy as np
import pytest

from reports.metrics import binned_mean, dice, iou, mask_scores, rmse, root_errors, summarize


def _squares():
    a = np.zeros((10, 10), bool)
    b = np.zeros((10, 10), bool)
    a[0:4, 0:4] = True   # 16 px
    b[2:6, 0:4] = True   # 16 px, 8 shared
    return a, b


def test_iou_and_dice_of_overlapping_squares():
    a, b = _squares()
    assert iou(a, b) == pytest.approx(8 / 24)
    assert dice(a, b) == pytest.approx(16 / 32)


def test_thresholds_apply_to_soft_predictions():
    _, ref = _squares()
    pred = ref * 0.97
    assert iou(pred, ref, 0.95) == 1.0
    assert iou(pred, ref, 0.99) == 0.0  # nothing reaches 0.99: empty vs non-empty
    scores = mask_scores(pred, ref)
    assert set(scores) == {"rmse", "iou@0.5", "dice@0.5", "iou@0.95", "dice@0.95", "iou@0.99", "dice@0.99",
                           "iou_thin@0.5"}


def test_two_empty_masks_have_no_score_and_batches_give_one_value_each():
    a, b = _squares()
    empty = np.zeros((10, 10), bool)
    assert np.isnan(iou(empty, empty)) and np.isnan(dice(empty, empty))
    assert iou(empty, a) == 0.0 and dice(a, empty) == 0.0  # one empty mask is a plain miss
    out = iou(np.stack([a, a, empty]), np.stack([a, b, empty]))
    np.testing.assert_allclose(out, [1.0, 8 / 24, np.nan])
    assert summarize(out)["n"] == 2 and summarize(out)["mean"] == pytest.approx((1 + 8 / 24) / 2)


def test_where_counts_only_its_pixels_and_axes_none_gives_one_value():
    a, b = _squares()
    top = np.zeros((10, 10), bool)
    top[:3] = True  # rows 0-2: a has 12 px there, b has 4 (row 2), all shared
    assert iou(a, b, where=top) == pytest.approx(4 / 12)
    assert np.isnan(iou(a, b, where=np.zeros_like(top)))
    vol_a, vol_b = np.stack([a, a]), np.stack([a, b])  # (2, 10, 10) voxels: one value over all axes
    assert iou(vol_a, vol_b, axes=None) == pytest.approx((16 + 8) / (16 + 24))


def test_root_errors_measure_g_in_the_floor_plane():
    up = np.array([0.0, 0.6, 0.8])  # a tilted floor
    along, across = 0.5 * up, np.array([0.03, 0.0, 0.0])  # 50 cm off the floor is no g error
    e = root_errors(along + across, 1.5, np.zeros(3), 1.6, up)
    assert e["g_err_cm"] == pytest.approx(3.0) and e["h_err_pct"] == pytest.approx(100 * 0.1 / 1.6)
    batch = root_errors(np.zeros((4, 3)), np.full(4, 2.0), np.tile(across, (4, 1)), np.full(4, 2.0))
    np.testing.assert_allclose(batch["g_err_cm"], 3.0)
    np.testing.assert_allclose(batch["h_err_pct"], 0.0)


def test_rmse_on_unit_range():
    ref = np.zeros((4, 4), bool)
    ref[:2] = True
    pred = np.full((4, 4), 0.5)
    assert rmse(pred, ref) == pytest.approx(0.5)


def test_shape_mismatch_is_an_error():
    with pytest.raises(ValueError, match="shape"):
        iou(np.zeros((3, 3)), np.zeros((4, 4)))


def test_summaries_and_bins():
    s = summarize([1.0, 3.0, np.nan])
    assert s == {"mean": 2.0, "std": 1.0, "median": 2.0, "n": 2}
    b = binned_mean([1, 2, 3, 10], [5, 6, 15, 180], np.arange(0, 181, 10))
    assert b["mean"][0] == 1.5 and b["mean"][1] == 3 and b["mean"][17] == 10  # 180 falls in the last bin
    assert b["count"].sum() == 4 and np.isnan(b["mean"][5])


def test_thin_parts_are_the_limbs_an_opening_removes():
    from reports.metrics import thin_iou, thin_region

    yy, xx = np.mgrid[:40, :40]
    ref = ((yy - 20) / 15) ** 2 + ((xx - 18) / 6) ** 2 <= 1  # a torso 12 px wide: survives a 5 px opening
    ref[15:17, 24:36] = True  # an arm 2 px thick: removed by it
    region = thin_region(ref)
    assert region[16, 30] and not region[20, 17]  # the arm, not the torso
    blob = ref.copy()
    blob[15:17, 24:36] = False  # a prediction that misses the arm
    assert thin_iou(ref, ref) == 1.0
    assert thin_iou(blob, ref) < 0.2 and iou(blob, ref) > 0.85  # the overall IoU hardly notices
    empty = np.zeros((40, 40), bool)
    assert np.isnan(thin_iou(empty, empty))  # nothing to compare: undefined, not perfect
