import pytest

torch = pytest.importorskip("torch")

from calib.errors import InputError  # noqa: E402
from studio.canonical.checkpoint import load_model, save_checkpoint  # noqa: E402
from studio.canonical.model import ModelConfig, build_model  # noqa: E402

CFG = ModelConfig(n=32, n_down=2, latent_kernel=3, base_channels=4, latent_channels=8)


def test_round_trip_keeps_config_and_weights(tmp_path):
    torch.manual_seed(0)
    model = build_model(CFG).eval()
    path = save_checkpoint(tmp_path / "m.pt", model, CFG, meta={"note": "test"})
    loaded, cfg, blob = load_model(path)
    assert cfg == CFG and blob["meta"]["note"] == "test"
    x = torch.randn(1, 2, 32, 32)
    assert torch.allclose(model(x), loaded(x))


def test_other_architecture_gives_a_one_line_error(tmp_path):
    path = save_checkpoint(tmp_path / "m.pt", build_model(CFG), CFG)
    other = ModelConfig(n=32, n_down=2, latent_kernel=5, base_channels=4, latent_channels=8)
    with pytest.raises(InputError) as e:
        load_model(path, expect=other)
    msg = str(e.value)
    assert "latent_kernel 3 vs 5" in msg and str(path) in msg and "\n" not in msg


def test_damaged_or_foreign_files_give_clear_errors(tmp_path):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(InputError, match="not a readable checkpoint"):
        load_model(bad)
    foreign = tmp_path / "foreign.pt"
    torch.save({"weights": 1}, foreign)
    with pytest.raises(InputError, match="not a studio shadow-CNN checkpoint"):
        load_model(foreign)
    with pytest.raises(InputError, match="not found"):
        load_model(tmp_path / "missing.pt")
    blob = torch.load(save_checkpoint(tmp_path / "m.pt", build_model(CFG), CFG), weights_only=False)
    blob["model"]["latent_channels"] = 16  # config no longer matches the weights
    torch.save(blob, tmp_path / "mismatch.pt")
    with pytest.raises(InputError, match="do not match"):
        load_model(tmp_path / "mismatch.pt")
