"""``studio process`` end to end on a tiny synthetic sequence (masks from the true mesh, tiny renders)."""

import json

import pytest

from calib.errors import InputError
from studio.pipeline.hull_stage import HullConfig
from studio.pipeline.process import ProcessOptions, run_process
from studio.pipeline.scene import SceneRequest
from studio.synth.sequence import SequenceSpec, write_sequence


@pytest.fixture(scope="module")
def tiny_sequence(tmp_path_factory):
    from studio.synth.characters import make_character
    from studio.synth.ring import RingSpec

    root = tmp_path_factory.mktemp("proc") / "seq"
    spec = SequenceSpec(frames=2, ring=RingSpec(n=6, image_size=(96, 72)), rgb_cameras=())
    write_sequence(root, make_character("CesiumMan"), spec)
    return root


@pytest.fixture(scope="module")
def tiny_checkpoint(tmp_path_factory):
    from studio.canonical.checkpoint import save_checkpoint
    from studio.canonical.model import ModelConfig, build_model

    cfg = ModelConfig(n=32, n_down=2, latent_kernel=3, base_channels=4, latent_channels=8)
    return save_checkpoint(tmp_path_factory.mktemp("ckpt") / "m.pt", build_model(cfg), cfg, meta={"pad": 1.3})


def test_process_scores_and_renders(tiny_sequence, tiny_checkpoint, tmp_path):
    out = tmp_path / "out"
    summary = run_process(ProcessOptions(scene=SceneRequest(seq_dir=tiny_sequence), out=out,
                                         checkpoint=tiny_checkpoint, hull=HullConfig(resolution=48),
                                         preset="tiny", samples=2))
    rows = summary["frames"]
    assert [r["frame"] for r in rows] == [0, 1]
    # the hull is a good baseline even at this size; an untrained CNN is scored, not trusted
    assert all(r["key/hull_vs_truth_iou"] > 0.6 for r in rows)
    assert all(0.0 <= r["key/cnn_vs_hull_iou"] <= 1.0 for r in rows)
    assert all(r["hull_g_err_cm"] < 10 for r in rows)
    saved = json.loads((out / "scores.json").read_text())
    assert saved["camera"] == "cam00" and "render" in saved["timings_s"]
    assert (out / "scores.csv").read_text().splitlines()[0].startswith("frame,")
    for variant in ("none", "hull", "canonical"):
        assert (out / "render" / variant / "000001.png").is_file()
    assert (out / "cnn" / "key" / "000000.png").is_file() and (out / "recon" / "meshes" / "000000.ply").is_file()


def test_process_refuses_to_overwrite(tiny_sequence, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    with pytest.raises(InputError, match="already exists"):
        run_process(ProcessOptions(scene=SceneRequest(seq_dir=tiny_sequence), out=out, render=False))
