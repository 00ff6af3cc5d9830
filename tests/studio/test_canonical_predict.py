import numpy as np
import pytest

torch = pytest.importorskip("torch")

from calib.camera import Camera  # noqa: E402
from calib.errors import InputError  # noqa: E402
from recon.raster import rasterize_silhouette  # noqa: E402
from studio.canonical.checkpoint import save_checkpoint  # noqa: E402
from studio.canonical.model import ModelConfig, build_model  # noqa: E402
from studio.canonical.predict import ShadowPredictor  # noqa: E402
from tests.studio.standin import StandInPerson  # noqa: E402

TINY = ModelConfig(n=32, n_down=2, latent_kernel=3, base_channels=4, latent_channels=8)


def _view():
    """(camera, (120, 160) mask): the stand-in person seen from 3 m."""
    person = StandInPerson()
    cam = Camera.look_at([3.0, 0.0, 2.0], [0, 0, 0.9], image_size=(160, 120), fov_deg=60)
    return cam, rasterize_silhouette(person.pose(2.0), person.faces, cam)


def _tiny_checkpoint(tmp_path):
    """An untrained N = 32 model saved as ``tmp_path/m.pt``."""
    return save_checkpoint(tmp_path / "m.pt", build_model(TINY), TINY, meta={"pad": 1.3})


def test_predicts_one_shadow_per_light(tmp_path):
    path = _tiny_checkpoint(tmp_path)
    cam, mask = _view()
    lights = np.array([[3.0, 0.5, 2.5], [0.0, 3.0, 2.5]])
    out = ShadowPredictor(path).predict(mask, cam, lights)
    assert out.shadows.shape == (2, 32, 32) and out.canonical_mask.shape == (32, 32)
    assert 0.0 <= out.shadows.min() and out.shadows.max() <= 1.0
    assert out.theta[0] < 15 and 80 < out.theta[1] < 100  # measured about O, not the origin
    assert abs(out.frame.h - 1.75) < 0.15


def test_missing_weights_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="not found"):
        ShadowPredictor(tmp_path / "nope.pt")


def test_a_prior_model_reads_baseline_b(tmp_path, monkeypatch):
    cfg = ModelConfig(n=32, in_channels=3, n_down=2, latent_kernel=3, base_channels=4, latent_channels=8,
                      prior=True)
    path = save_checkpoint(tmp_path / "m.pt", build_model(cfg), cfg, meta={"pad": 1.3})
    cam, mask = _view()
    predictor = ShadowPredictor(path)
    seen = []
    forward = predictor.model.forward
    monkeypatch.setattr(predictor.model, "forward", lambda x: seen.append(x) or forward(x))
    out = predictor.predict(mask, cam, np.array([[0.0, 3.0, 2.5]]))
    assert out.shadows.shape == (1, 32, 32) and seen[0].shape == (1, 3, 32, 32)
    assert (seen[0][0, 2] > 0).sum() > 20  # the prior channel holds a shadow, not a blank map


def test_flip_averaging_makes_the_cnn_mirror_equivariant():
    """With horizontal-flip test-time averaging, mirroring the input mirrors the output exactly
    (an untrained model is not equivariant by itself)."""
    from studio.canonical.inputs import forward

    torch.manual_seed(0)
    model = build_model(TINY).eval()
    x = np.random.default_rng(0).random((2, 2, 32, 32)).astype(np.float32)
    plain, mirrored = forward(model, x), forward(model, x[..., ::-1].copy())
    assert np.abs(plain - mirrored[..., ::-1]).max() > 1e-3  # not equivariant without it
    np.testing.assert_allclose(forward(model, x, flip=True), forward(model, x[..., ::-1].copy(), flip=True)[..., ::-1],
                               atol=1e-6)
    assert forward(model, x, flip=True).shape == (2, 32, 32)


def test_the_checkpoint_says_which_root_to_canonicalise_on(tmp_path):
    cfg = TINY
    model = build_model(cfg)
    roots = {}
    for stored in (None, "estimated", "learned", "true"):
        meta = {"pad": 1.3} if stored is None else {"pad": 1.3, "root": stored}
        roots[stored] = ShadowPredictor(save_checkpoint(tmp_path / f"{stored}.pt", model, cfg, meta=meta)).root
    assert roots == {None: "estimated", "estimated": "estimated", "learned": "learned", "true": "learned"}
    bad = save_checkpoint(tmp_path / "bad.pt", model, cfg, meta={"pad": 1.3, "root": "guessed"})
    with pytest.raises(InputError, match="meta root must be one of"):
        ShadowPredictor(bad)
    cam, mask = _view()
    a = ShadowPredictor(tmp_path / "None.pt").predict(mask, cam, [[3.0, 0.5, 2.5]])
    b = ShadowPredictor(tmp_path / "learned.pt").predict(mask, cam, [[3.0, 0.5, 2.5]])
    assert not np.allclose(a.frame.g, b.frame.g)  # the root net moved g


def test_an_unusual_mask_gets_baseline_b_when_the_fallback_is_on(tmp_path):
    from dataclasses import replace

    from studio.canonical.baseline_inflate import inflated_shadow
    from studio.canonical.ood import MaskShapeModel

    path = _tiny_checkpoint(tmp_path)
    cam, mask = _view()
    lights = np.array([[3.0, 0.5, 2.5], [0.0, 3.0, 2.5]])
    assert ShadowPredictor(path, fallback="inflated").shape is None  # no m.ood.json: nothing to test shapes by
    plain = ShadowPredictor(path).predict(mask, cam, lights)
    replace(MaskShapeModel.load(), threshold=1e-3).save(tmp_path / "m.ood.json")  # every mask is unusual
    guarded = ShadowPredictor(path, fallback="inflated")
    out = guarded.predict(mask, cam, lights)
    assert plain.fallback is None and "unusual mask shape" in out.fallback and "baseline (b)" in out.fallback
    for k, L in enumerate(lights):
        assert np.array_equal(out.shadows[k], inflated_shadow(out.canonical_mask, cam.center, out.frame, L))
    assert not np.array_equal(out.shadows, plain.shadows)
    assert ShadowPredictor(path, fallback="none").predict(mask, cam, lights).fallback is None
    with pytest.raises(InputError, match="fallback"):
        ShadowPredictor(path, fallback="hull")
