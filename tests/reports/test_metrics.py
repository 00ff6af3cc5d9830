import numpy as np
import pytest

from reports.metrics import binned_mean, dice, iou, mask_scores, rmse, summarize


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
    assert set(scores) == {"rmse", "iou@0.5", "dice@0.5", "iou@0.95", "dice@0.95", "iou@0.99", "dice@0.99"}


def test_empty_masks_agree_and_batches_give_one_value_each():
    a, b = _squares()
    empty = np.zeros((10, 10), bool)
    assert iou(empty, empty) == 1.0 and dice(empty, empty) == 1.0
    out = iou(np.stack([a, a]), np.stack([a, b]))
    np.testing.assert_allclose(out, [1.0, 8 / 24])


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
