from dataclasses import replace

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from calib.camera import Camera  # noqa: E402
from calib.errors import InputError  # noqa: E402
from calib.virtual import CanonicalFrame  # noqa: E402
from recon.raster import rasterize_silhouette  # noqa: E402
from studio.canonical import root_net  # noqa: E402
from studio.canonical.canonicalize import canonical_mask, estimate_subject  # noqa: E402
from studio.canonical.root_net import (MAX_SHIFT, RootNetConfig, RootRefiner, build_root_net, load_root_net,  # noqa: E402
                                       offset_targets, predict_offsets, root_axes, root_inputs, save_root_net,
                                       subject_from_mask)
from studio.canonical.root_train import RootTrainSettings, fit_root_net, g_errors_cm, split_arrays  # noqa: E402
from studio.canonical.data import load_split  # noqa: E402
from tests.studio.standin import StandInPerson, StandInSource, tiny_dataset_config  # noqa: E402

UP = np.array([0.0, 0.0, 1.0])


def _view():
    person = StandInPerson()
    cam = Camera.look_at([3.0, 0.5, 2.0], [0, 0, 0.9], image_size=(160, 120), fov_deg=60)
    return rasterize_silhouette(person.pose(2.0), person.faces, cam), cam


class _Constant(torch.nn.Module):
    """A stand-in root net that answers ``offset`` (lateral, depth) in units of h, its lateral part signed by
    which half of the mask holds more of it, so that a mirrored mask gets the mirrored offset (as the
    trained net has learned to do) and flip averaging keeps it."""

    def __init__(self, offset):
        super().__init__()
        self.offset = torch.tensor([offset], dtype=torch.float32)

    def forward(self, x, s):
        ramp = torch.linspace(-1, 1, x.shape[-1])
        side = torch.sign((x * ramp).sum(dim=(1, 2, 3)))
        return torch.stack([self.offset[0, 0] * side, self.offset[0, 1].expand(len(x))], 1)


def _lateral_sign(mask, cam, est):
    frame = CanonicalFrame(est.g, est.h, n=128, pad=1.3, up=UP)
    x, _ = root_inputs(canonical_mask(mask, cam, frame), cam.center, frame.center, frame.h, UP)
    return float(np.sign((x * np.linspace(-1, 1, x.shape[-1])).sum()))


def _refiner(offset, shape=None):
    r = RootRefiner.__new__(RootRefiner)
    r.model, r.cfg, r.meta, r.shape = _Constant(offset), RootNetConfig(), {}, shape
    return r


def test_lateral_is_the_canonical_cameras_image_right():
    g, eye = np.array([0.5, -0.2, 0.0]), np.array([3.0, 1.0, 2.0])
    lateral, depth = root_axes(g, eye, UP)
    assert abs(lateral @ UP) < 1e-12 and abs(depth @ UP) < 1e-12 and abs(lateral @ depth) < 1e-12
    cam = CanonicalFrame(g, 1.8).camera(eye)
    u0, u1 = cam.project(np.array([g, g + 0.1 * lateral]))[:, 0]
    assert u1 > u0  # +lateral is +u, so a mirrored mask mirrors the lateral offset
    assert (g - eye) @ depth > 0


def test_targets_moved_by_their_own_offsets_land_on_the_truth():
    rng = np.random.default_rng(0)
    g = np.c_[rng.normal(size=(5, 2)), np.zeros(5)]
    g_true = g + np.c_[rng.normal(0, 0.2, size=(5, 2)), np.zeros(5)]
    eye = np.c_[rng.normal(0, 3, size=(5, 2)), np.full(5, 2.0)]
    h = rng.uniform(1.5, 1.9, 5)
    y = offset_targets(g, g_true, h, eye, UP)
    arrays = {"g": g, "g_true": g_true, "eye": eye, "h": h}
    assert np.allclose(g_errors_cm(arrays, y), 0.0, atol=1e-4)
    assert np.allclose(g_errors_cm(arrays, np.zeros((5, 2))), 100 * np.linalg.norm(g_true - g, axis=1))


def test_inputs_are_the_mask_at_half_size_and_the_cameras_elevation():
    canon = np.zeros((128, 128), bool)
    canon[40:100, 50:70] = True
    x, s = root_inputs(canon, eye=[3.0, 0.0, 0.9 + 3.0], center=[0.0, 0.0, 0.9], h=1.8, up=UP)
    assert x.shape == (1, 64, 64) and x.sum() == pytest.approx(canon.sum() / 4)
    assert s[0] == pytest.approx(np.pi / 4) and s[1] == pytest.approx(np.hypot(3, 3) / 1.8 / 5)
    with pytest.raises(InputError, match="128 x 128"):
        root_inputs(np.zeros((64, 64)), [3, 0, 2], [0, 0, 0.9], 1.8, UP)


def test_refine_moves_g_along_the_axes_by_h_and_measures_h_again():
    mask, cam = _view()
    est = estimate_subject(mask, cam)
    out = _refiner([0.1, -0.05]).refine(est, mask, cam, UP)
    lateral, depth = root_axes(est.g, cam.center, UP)
    sign = _lateral_sign(mask, cam, est)
    assert sign != 0
    assert np.allclose(out.g, est.g + est.h * (0.1 * sign * lateral - 0.05 * depth))
    assert out.root == "learned" and abs(out.h - est.h) < 0.1 and out.h != est.h


def test_flip_averaging_cancels_a_lateral_offset_that_ignores_the_mirror_and_keeps_one_that_follows_it():
    x = np.zeros((2, 1, 64, 64), np.float32)
    x[:, 0, 10:50, 5:30] = 1.0  # off to the left
    s = np.ones((2, 2), np.float32)
    assert np.allclose(predict_offsets(_Constant([0.1, -0.05]), x, s), [[-0.1, -0.05]] * 2)

    class Blind(torch.nn.Module):
        def forward(self, x, s):
            return torch.tensor([[0.1, -0.05]]).expand(len(x), 2)

    assert np.allclose(predict_offsets(Blind(), x, s), [[0.0, -0.05]] * 2)
    assert predict_offsets(Blind(), x[:0], s[:0]).shape == (0, 2)


def test_pool_one_reads_the_mask_at_full_size():
    cfg = RootNetConfig(channels=4, hidden=8, pool=1)
    y = build_root_net(cfg)(torch.zeros(3, 1, 128, 128), torch.zeros(3, 2))
    assert cfg.side == 128 and y.shape == (3, 2)
    x, _ = root_inputs(np.ones((128, 128)), [3, 0, 2], [0, 0, 0.9], 1.8, UP, pool=1)
    assert x.shape == (1, 128, 128)
    with pytest.raises(ValueError, match="pool"):
        RootNetConfig(pool=3)


def test_refine_keeps_the_estimate_for_an_unusual_shape_or_a_wild_offset():
    mask, cam = _view()
    est = estimate_subject(mask, cam)

    class Unusual:
        def unusual(self, canon):
            return "far from the training masks"

    kept = _refiner([0.1, 0.0], shape=Unusual()).refine(est, mask, cam, UP)
    assert np.array_equal(kept.g, est.g) and "unusual" in kept.root
    wild = _refiner([MAX_SHIFT, 0.1]).refine(est, mask, cam, UP)
    assert np.array_equal(wild.g, est.g) and "would move g" in wild.root


def test_the_shipped_root_net_loads_and_corrects_a_view_by_less_than_half_its_height():
    mask, cam = _view()
    est = estimate_subject(mask, cam)
    out = subject_from_mask(mask, cam, root="learned")
    assert np.isfinite(out.g).all() and np.linalg.norm(out.g - est.g) <= MAX_SHIFT * est.h
    assert subject_from_mask(mask, cam).root == "estimated"
    with pytest.raises(InputError, match="'estimated' or 'learned'"):
        subject_from_mask(mask, cam, root="true")


def test_weights_round_trip_and_damaged_files_are_input_errors(tmp_path):
    cfg = RootNetConfig(channels=4, hidden=8)
    model = build_root_net(cfg)
    path = save_root_net(tmp_path / "r.pt", model, cfg, {"note": "test"})
    loaded, cfg2, meta = load_root_net(path)
    x, s = torch.zeros(2, 1, 64, 64), torch.ones(2, 2)
    assert cfg2 == cfg and meta == {"note": "test"} and torch.allclose(loaded(x, s), model(x, s))
    (tmp_path / "bad.pt").write_bytes(b"not torch")
    with pytest.raises(InputError, match="not a readable root net"):
        load_root_net(tmp_path / "bad.pt")
    with pytest.raises(InputError, match="not found"):
        load_root_net(tmp_path / "missing.pt")


@pytest.fixture(scope="module")
def root_data(tmp_path_factory):
    from studio.synth.dataset import generate_dataset

    out = tmp_path_factory.mktemp("rootds")
    generate_dataset(out, StandInSource(), replace(tiny_dataset_config(), n=128), n_train=16, n_test=1)
    return out


def test_fit_writes_the_best_epoch_and_refuses_other_datasets(root_data, tmp_path):
    arrays = split_arrays(load_split(root_data, "train"))
    assert arrays["x"].shape[1:] == (1, 64, 64) and arrays["y"].shape[1] == 2
    out = tmp_path / "r.pt"
    result = fit_root_net([root_data], out, RootTrainSettings(epochs=2, batch_size=4), RootNetConfig(channels=4, hidden=8))
    _, _, meta = load_root_net(out)
    assert len(result["history"]) == 2 and meta["val_g_err_cm"] == pytest.approx(result["val_g_err_cm"])
    with pytest.raises(InputError, match="already exists"):
        fit_root_net([root_data], out, RootTrainSettings(epochs=1))
    small = tmp_path / "small"
    from studio.synth.dataset import generate_dataset

    generate_dataset(small, StandInSource(), tiny_dataset_config(), n_train=8, n_test=1)
    with pytest.raises(InputError, match="N = 32"):
        fit_root_net([small], tmp_path / "s.pt", RootTrainSettings(epochs=1))


def test_the_command_trains_at_full_size_and_refuses_a_bad_pool(root_data, tmp_path, capsys):
    from studio.cli import main

    out = tmp_path / "full.pt"
    assert main(["train-root", str(root_data), "--out", str(out), "--epochs", "1", "--batch-size", "4",
                 "--pool", "1", "--channels", "4"]) == 0
    assert load_root_net(out)[1] == RootNetConfig(channels=4, pool=1)
    assert main(["train-root", str(root_data), "--out", str(tmp_path / "p3.pt"), "--pool", "3"]) == 1
    assert "pool must be 1, 2 or 4" in capsys.readouterr().err


def test_a_refiner_is_loaded_once(monkeypatch):
    calls = []
    monkeypatch.setattr(root_net, "_REFINERS", {})
    monkeypatch.setattr(root_net, "RootRefiner", lambda path=None: calls.append(path) or object())
    assert root_net.refiner() is root_net.refiner() and len(calls) == 1
