"""The CNN stage's frames: the CNN on its weights' root, the baselines on the learned root."""

import numpy as np
import pytest

pytest.importorskip("torch")


def _scene_and_predictor(tiny_synthetic):
    from studio.canonical.predict import ShadowPredictor
    from studio.pipeline.scene import SceneRequest, build_scene

    seq, ckpt = tiny_synthetic
    return build_scene(SceneRequest(seq_dir=seq)), ShadowPredictor(ckpt)


def test_the_baselines_run_on_the_learned_root_and_a_given_frame_serves_all(tiny_synthetic):
    from studio.canonical.root_net import subject_from_mask
    from studio.pipeline.cnn_stage import cnn_frame

    scene, predictor = _scene_and_predictor(tiny_synthetic)
    assert predictor.root == "estimated"  # a checkpoint without meta["root"]
    preds = cnn_frame(scene, predictor, 0)
    cam, mask = scene.seq.rig[scene.mono], scene.seq.mask(scene.mono, 0)
    learned = subject_from_mask(mask, cam, scene.floor, scene.up, root="learned")
    assert preds["baseline_a"].canonical is preds["baseline_b"].canonical
    assert np.allclose(preds["baseline_b"].canonical.g, learned.g)
    assert np.allclose(preds["cnn"].canonical.g, subject_from_mask(mask, cam, scene.floor, scene.up).g)
    given = preds["baseline_b"].canonical
    again = cnn_frame(scene, predictor, 0, canonical=given)
    assert all(p.canonical is given for p in again.values())
    alone = cnn_frame(scene, predictor, 0, canonical=given, baselines=False)  # the temporal stage's root track
    assert list(alone) == ["cnn"] and np.array_equal(alone["cnn"].shadows, again["cnn"].shadows)


def test_a_learned_root_model_shares_its_frame_with_the_baselines(tiny_synthetic):
    from studio.pipeline.cnn_stage import cnn_frame

    scene, predictor = _scene_and_predictor(tiny_synthetic)
    predictor.root = "learned"
    preds = cnn_frame(scene, predictor, 1)
    assert preds["cnn"].canonical is preds["baseline_a"].canonical is preds["baseline_b"].canonical
