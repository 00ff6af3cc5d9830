from studio.pipeline import sweep
from studio.pipeline.hull_stage import HullConfig, run_hull_stage
from studio.pipeline.scene import SceneRequest, build_scene


def test_camera_subset_spreads_over_the_ring():
    names = [f"cam{i:02d}" for i in range(8)]
    assert sweep.camera_subset(names, 4) == ["cam00", "cam02", "cam04", "cam06"]
    assert len(sweep.camera_subset(names, 6)) == 6


def test_sweep_times_and_scores_each_setting(tmp_path, monkeypatch):
    from studio.synth.characters import make_character
    from studio.synth.ring import RingSpec
    from studio.synth.sequence import SequenceSpec, write_sequence

    seq = tmp_path / "seq"
    write_sequence(seq, make_character("CesiumMan"), SequenceSpec(frames=2, ring=RingSpec(n=6, image_size=(96, 72)),
                                                                  rgb_cameras=()))
    monkeypatch.setattr(sweep, "RESOLUTIONS", (24, 40))
    monkeypatch.setattr(sweep, "CAMERA_COUNTS", (4, 8))  # 8 > 6 cameras: left out
    scene = build_scene(SceneRequest(seq_dir=seq))
    cfg = HullConfig(resolution=40, texture_size=32)
    points = sweep.run_sweep(scene, cfg, run_hull_stage(scene, cfg).frames)
    assert [p["label"] for p in points] == ["hull R=40 (this run)", "hull R=24", "hull 4 cams"]
    for p in points:
        assert p["seconds_per_frame"] > 0 and 0.3 < p["score"] <= 1.0 and p["frames"] == 2
