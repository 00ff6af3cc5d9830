import pytest

torch = pytest.importorskip("torch")

from studio.canonical.model import ModelConfig, build_model, count_parameters, forward_flops  # noqa: E402


def test_paper_layout_has_about_3_8_million_parameters():
    cfg = ModelConfig.paper(512)
    assert cfg.latent_size == 32 and cfg.latent_kernel == 15 and cfg.n_transform == 4
    assert 3.5e6 < count_parameters(build_model(cfg)) < 4.2e6


@pytest.mark.parametrize("kw", [{}, {"skips": True}, {"separable": True}, {"in_channels": 3}])
def test_output_shape_and_range(kw):
    cfg = ModelConfig(n=32, n_down=2, latent_kernel=3, base_channels=4, latent_channels=8, **kw)
    y = build_model(cfg)(torch.randn(2, cfg.in_channels, 32, 32))
    assert y.shape == (2, 1, 32, 32)
    assert float(y.abs().max()) <= 1.0


def test_separable_variant_is_smaller_and_cheaper():
    dense, sep = ModelConfig(n=64, n_down=2), ModelConfig(n=64, n_down=2, separable=True)
    assert count_parameters(build_model(sep)) < 0.4 * count_parameters(build_model(dense))
    assert forward_flops(sep) < 0.6 * forward_flops(dense)


def test_bad_configs_are_refused():
    with pytest.raises(ValueError, match="divisible"):
        ModelConfig(n=100, n_down=3)
    with pytest.raises(ValueError, match="odd"):
        ModelConfig(latent_kernel=4)
    with pytest.raises(ValueError, match="unknown"):
        ModelConfig.from_dict({"n": 64, "colour": 1})
