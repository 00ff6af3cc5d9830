"""``studio bench temporal-limits`` on a 2-camera, 3-frame, 64x48 sequence: the bounds and the smoothers."""

import json

import pytest

from studio.cli import main


@pytest.fixture
def tiny(tiny_synthetic):
    return tiny_synthetic


def test_bounds_and_smoothers(tiny, tmp_path):
    seq, ckpt = tiny
    out = tmp_path / "limits.json"
    assert main(["bench", "temporal-limits", str(seq), "--out", str(out), "--checkpoint", str(ckpt),
                 "--resolution", "32", "--temporal", "median:window=3"]) == 0
    doc = json.loads(out.read_text())
    rows = {r["method"]: r for r in doc["results"]}
    assert set(rows) == {"cnn", "cnn_track", "cnn_median_window3", "cnn_static", "truth"}
    assert rows["truth"]["vs_truth_iou"] == pytest.approx(1.0)  # the perfect predictor, scored as the others
    assert rows["cnn"]["cut_vs_cnn"] == pytest.approx(0.0)
    for r in rows.values():
        assert r["temporal_err"] >= 0 and r["cut_vs_cnn"] == pytest.approx(1 - r["temporal_err"] / rows["cnn"]["temporal_err"])
    assert doc["static_window"] == 3 and out.with_suffix(".png").is_file()
    assert main(["bench", "temporal-limits", str(seq), "--out", str(out), "--checkpoint", str(ckpt)]) == 1  # no --force


def test_a_sequence_without_truth_is_refused(tiny, tmp_path):
    import shutil

    seq = tmp_path / "seq"
    shutil.copytree(tiny[0], seq)
    shutil.rmtree(seq / "truth")
    assert main(["bench", "temporal-limits", str(seq), "--out", str(tmp_path / "x.json"),
                 "--checkpoint", str(tiny[1])]) == 1
