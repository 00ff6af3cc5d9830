"""``studio eval CKPT SEQ``: the CNN and both baselines scored on a synthetic sequence's true mesh."""

import json

import pytest

pytest.importorskip("torch")

from studio.cli import main  # noqa: E402


@pytest.fixture(scope="module")
def sequence(tmp_path_factory):
    from studio.synth.characters import make_character
    from studio.synth.ring import RingSpec
    from studio.synth.sequence import SequenceSpec, write_sequence

    root = tmp_path_factory.mktemp("seq_eval") / "seq"
    write_sequence(root, make_character("CesiumMan"), SequenceSpec(frames=2, ring=RingSpec(n=2, image_size=(160, 120)),
                                                                   rgb_cameras=()))
    return root


def test_sequence_eval_scores_every_method_and_the_subject(sequence, tmp_path):
    from studio.canonical.checkpoint import save_checkpoint
    from studio.canonical.model import ModelConfig, build_model

    cfg = ModelConfig(n=32, n_down=2, latent_kernel=3, base_channels=4, latent_channels=8)
    ckpt = save_checkpoint(tmp_path / "m.pt", build_model(cfg), cfg, meta={"pad": 1.3})
    out = tmp_path / "eval"
    assert main(["eval", str(ckpt), str(sequence), "--out", str(out), "--lights", "3", "--threads", "1"]) == 0
    r = json.loads((out / "eval_sequence.json").read_text())
    assert len(r["rows"]) == 2 * 2 * 3  # frames x cameras x lights
    s = r["summary_over_frames"]
    for method in ("cnn", "baseline_a", "baseline_b"):
        assert 0.0 <= s[f"{method}_iou"]["mean"] <= s[f"{method}_dice"]["mean"] <= 1.0
    assert s["baseline_b_iou"]["mean"] > 0.3  # a real shadow of CesiumMan, not an empty map
    g = r["subject"]["g_err_cm"]["mean"]
    assert 0.0 < g < 40.0 and set(r["subject"]["g_err_cm_by_camera"]) == set(r["cameras"])
    md = (out / "eval_sequence.md").read_text()
    assert "baseline_b" in md and "g error" in md
    import cv2

    grid = cv2.imread(str(out / "examples.png"))
    assert grid.shape == (2 * 3 * 34, 4 * 34, 3)  # cameras x lights rows; mask + 3 methods, 32 px + border
    assert cv2.imread(str(out / "theta_iou.png")) is not None



def test_the_cnn_can_be_scored_on_the_learned_root(tiny_synthetic, tmp_path):
    from calib.errors import InputError
    from studio.bench.eval_sequence import evaluate_sequence

    seq, ckpt = tiny_synthetic
    est, _ = evaluate_sequence(ckpt, seq, n_lights=1, limit=1)
    learned, _ = evaluate_sequence(ckpt, seq, n_lights=1, limit=1, root="learned")
    assert (est["root"], learned["root"]) == ("estimated", "learned")
    assert est["subject"]["g_err_cm"]["mean"] != learned["subject"]["g_err_cm"]["mean"]
    with pytest.raises(InputError, match="estimated or the learned root"):
        evaluate_sequence(ckpt, seq, n_lights=1, limit=1, root="true")
