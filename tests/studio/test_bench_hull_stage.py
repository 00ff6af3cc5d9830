"""``studio bench hull-stage`` at toy size: every piece timed, the end-to-end numbers, JSON and chart
(no timing assertions: the full-size numbers are docs/bench/hull_stage.md)."""

import json

from studio.bench.hull_stage import PIECES, run_bench_hull_stage
from studio.commands.bench_hull import BenchHullStageConfig
from studio.synth.sequence import SequenceSpec, write_sequence


def test_bench_hull_stage_writes_every_piece(tmp_path):
    from studio.synth.characters import make_character
    from studio.synth.ring import RingSpec

    seq = tmp_path / "seq"
    write_sequence(seq, make_character("CesiumMan"), SequenceSpec(frames=2, ring=RingSpec(n=6, image_size=(96, 72)),
                                                                  rgb_cameras=()))
    out = tmp_path / "bench" / "hull_stage.json"
    run_bench_hull_stage(BenchHullStageConfig(seq_dir=seq, out=out, repeat=1, resolution=32, open3d=False))
    doc = json.loads(out.read_text())
    assert [r["piece"] for r in doc["results"]] == list(PIECES)
    for r in doc["results"]:
        assert r["warm_ms"] > 0 and r["first_pass_ms"] >= r["warm_ms"], r
    assert doc["frames"] == [0, 1] and doc["cameras"] == 6 and doc["resolution"] == 32
    assert doc["hull_frame_ms"]["warm_ms"] > 0
    st = doc["run_hull_stage_s_per_frame"]
    assert 0 < st["min_s"] <= st["median_s"] and len(st["passes_s"]) == 1
    assert all(v > 0 for v in doc["one_off_ms"].values()) and set(doc["imports_ms"]) >= {"numpy", "recon.frame"}
    assert 0 < doc["baseline"]["fraction_outside_carving"] < 1 and "open3d" not in doc["baseline"]
    assert len(doc["load_average_1min"]) == 2 and doc["cpu_count"] >= 1 and "numpy" in doc["versions"]
    assert out.with_suffix(".png").stat().st_size > 1000
