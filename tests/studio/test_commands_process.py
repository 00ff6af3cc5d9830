"""``studio process`` through the CLI on a 2-camera, 3-frame, 64x48 sequence: metrics, videos, report."""

import json

import pytest

from studio.cli import main


@pytest.fixture
def tiny(tiny_synthetic):
    return tiny_synthetic


def test_process_cli_writes_metrics_videos_and_report(tiny, tmp_path, monkeypatch):
    from reports.video import video_frame_count
    from studio.pipeline import sweep as sweep_module

    monkeypatch.setattr(sweep_module, "RESOLUTIONS", (24,))  # keep the sweep tiny
    monkeypatch.setattr(sweep_module, "REFERENCE_SAMPLES", 16)
    seq, ckpt = tiny
    out = tmp_path / "out"
    assert main(["process", str(seq), "--out", str(out), "--checkpoint", str(ckpt), "--resolution", "32",
                 "--temporal", "ema", "median:window=3", "--preset", "tiny", "--samples", "1",
                 "--render-mode", "fast", "--sweep"]) == 0
    scores = json.loads((out / "scores.json").read_text())
    methods = {"cnn", "baseline_a", "baseline_b", "cnn_track", "cnn_ema", "cnn_median_window3"}
    assert set(scores["methods"]) == methods and scores["best_temporal"] in methods - {"cnn", "baseline_a",
                                                                                         "baseline_b"}
    rows = scores["frames"]
    assert [r["frame"] for r in rows] == [0, 1, 2]
    for m in methods:
        for ref in ("hull", "truth"):
            v = rows[0][f"key/{m}_vs_{ref}_iou"]
            assert v is None or 0.0 <= v <= 1.0
        assert "key/" + m + "_flicker" not in rows[0]  # no previous frame
        for r in rows[1:]:
            assert r[f"key/{m}_flicker"] is None or 0.0 <= r[f"key/{m}_flicker"] <= 1.0
            assert r[f"key/{m}_temporal_err"] is None or r[f"key/{m}_temporal_err"] >= 0.0
    assert 0.0 <= rows[1]["key/hull_flicker"] <= 1.0 and rows[0]["hull_g_err_cm"] >= 0.0
    assert {"scene", "recon", "cnn", "temporal", "scores", "render", "report"} <= set(scores["timings"]["stages_s"])
    render = json.loads((out / "render" / "render.json").read_text())
    assert set(render["mean_scene_temporal"]["key"]) >= {"hull", "canonical", "temporal"}
    assert video_frame_count(out / "video" / "side_by_side.mp4") == 3
    assert video_frame_count(out / "video" / "canonical.mp4") == 3
    html = (out / "report.html").read_text(encoding="utf-8")
    for needle in ("video/side_by_side.mp4", "video/canonical.mp4", "charts/speed_accuracy.png",
                   "charts/iou_over_frames.png", "cnn_median_window3"):
        assert needle in html
    for chart in ("iou_over_frames", "flicker_over_frames", "dice_by_theta", "speed_accuracy"):
        assert (out / "charts" / f"{chart}.png").stat().st_size > 1000
    assert (out / "temporal" / "cnn_ema" / "key" / "000002.png").is_file()
    sweep = {p["label"]: p for p in scores["sweep"]}
    assert {"hull R=32 (this run)", "hull R=24", "fast (ray-cast shadows)"} <= set(sweep)
    assert all(p["seconds_per_frame"] > 0 for p in sweep.values())
    assert sweep["fast (ray-cast shadows)"]["score"] > 10  # dB against Cycles at more samples


def test_unknown_temporal_method_is_one_line(tiny, tmp_path, capsys):
    seq, ckpt = tiny
    assert main(["process", str(seq), "--out", str(tmp_path / "o"), "--checkpoint", str(ckpt),
                 "--temporal", "blur"]) == 1
    err = capsys.readouterr().err
    assert "blur" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_one_frame_with_temporal_smoothing_renders_without_a_temporal_variant(tiny, tmp_path):
    seq, ckpt = tiny
    out = tmp_path / "out"
    assert main(["process", str(seq), "--out", str(out), "--checkpoint", str(ckpt), "--resolution", "32",
                 "--frames", "1", "--temporal", "ema", "--preset", "tiny", "--samples", "1", "--no-report"]) == 0
    scores = json.loads((out / "scores.json").read_text())
    assert scores["best_temporal"] is None and scores["methods"] == ["cnn", "baseline_a", "baseline_b"]
    assert not (out / "render" / "temporal").exists() and (out / "render" / "canonical" / "000001.png").is_file()
