"""studio bench runs: its parsing of a run's console and folders, and the comparison of two runs."""

import json

from studio.bench.compare_runs import differences
from studio.bench.runs import _stages, redone


def test_redone_reads_the_resumed_runs_line():
    line = ("process: frames reused from the earlier run: recon 24 of 48, cnn 0 of\n48, render 0 of 48 "
            "(frames redone: recon 24, cnn 48, render 48)")
    assert redone(line) == {"recon": 24, "cnn": 48, "render": 48}
    assert redone("process: nothing changed since ...: reused 48 of 48 frames (frames redone: none)") is None


def test_stage_times_leave_the_render_build_out_of_the_per_frame_work(tmp_path):
    (tmp_path / "render").mkdir()
    (tmp_path / "scores.json").write_text(json.dumps({"frames": [{}, {}, {}, {}], "timings": {
        "stages_s": {"scene": 2.0, "recon": 1.0, "render": 10.0}, "per_frame_s": {"recon": 0.25, "render": 2.5}}}))
    (tmp_path / "render" / "render.json").write_text(json.dumps({"build_seconds": 6.0}))
    got = _stages(tmp_path)
    assert got["per_frame_work_s"] == {"recon": 0.25, "render": 1.0} and got["render_build_s"] == 6.0


def _run(folder, iou, ms, csv_ms="3.0", mesh=b"ply"):
    (folder / "recon").mkdir(parents=True)
    (folder / "recon" / "000000.ply").write_bytes(mesh)
    (folder / "scores.json").write_text(json.dumps({"means": {"cnn_iou": iou, "cnn_ms": ms},
                                                    "timings": {"stages_s": {"recon": ms}}}))
    (folder / "scores.csv").write_text(f"frame,cnn_iou,cnn_ms\n0,{iou},{csv_ms}\n")
    (folder / "report.html").write_text(f"took {ms} s")
    return folder


def test_differences_ignore_the_clock_and_nothing_else(tmp_path):
    a = _run(tmp_path / "a", 0.5, 1.0)
    assert differences(a, _run(tmp_path / "b", 0.5, 2.0, csv_ms="9.0")) == []  # only timings differ
    assert differences(a, _run(tmp_path / "c", 0.6, 1.0)) == ["scores.csv", "scores.json"]
    assert differences(a, _run(tmp_path / "d", 0.5, 1.0, mesh=b"other")) == ["recon/000000.ply"]
    (tmp_path / "d" / "extra.png").write_bytes(b"x")
    assert f"extra.png (only in {tmp_path / 'd'})" in differences(a, tmp_path / "d")
