import numpy as np
import pytest

torch = pytest.importorskip("torch")

from studio.canonical.checkpoint import load_model  # noqa: E402
from studio.canonical.model import ModelConfig, build_model  # noqa: E402
from studio.canonical.train import TrainSettings, evaluate_loss, last_path, split_validation, train  # noqa: E402
from studio.canonical.data import load_split  # noqa: E402
from studio.synth.dataset import DatasetConfig, generate_dataset  # noqa: E402
from tests.studio.standin import StandInSource  # noqa: E402

MODEL = ModelConfig(n=32, n_down=2, latent_kernel=3, base_channels=4, latent_channels=8)


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    out = tmp_path_factory.mktemp("ds")
    cfg = DatasetConfig(n=32, image_size=(96, 72), poses_per_character=2, views_per_pose=4, shard_size=16,
                        test_bodies=("b1",), test_motions=("m2",))
    generate_dataset(out, StandInSource(), cfg, n_train=16, n_test=1)
    return out


def test_two_steps_on_16_entries_lower_the_loss(data, tmp_path):
    s = TrainSettings(max_steps=2, batch_size=8, lr=1e-3, threads=1, flip=False)
    split = load_split(data, "train")
    everything = np.arange(len(split))
    torch.manual_seed(s.seed)
    before = evaluate_loss(build_model(MODEL), split, everything, "light", 16, "cpu")
    state = train(data, tmp_path / "m.pt", MODEL, s)
    assert state.step == 2
    model, _, _ = load_model(last_path(tmp_path / "m.pt"))
    after = evaluate_loss(model, split, everything, "light", 16, "cpu")
    assert after < before


def test_resume_continues_the_step_count(data, tmp_path):
    out = tmp_path / "m.pt"
    train(data, out, MODEL, TrainSettings(max_steps=1, batch_size=8, threads=1))
    state = train(data, out, MODEL, TrainSettings(max_steps=2, batch_size=8, threads=1), resume=True)
    assert state.step == 2 and state.epoch == 2 and len(state.history) == 2
    assert out.exists()


def test_validation_holds_out_whole_shards():
    shard = np.repeat(np.arange(20), 5)
    tr, va = split_validation(shard, 0.1)
    assert set(shard[va]) == {0, 10} and not set(shard[tr]) & {0, 10}
    tr, va = split_validation(np.zeros(20, int), 0.1)
    assert len(va) == 2 and len(tr) == 18


def test_time_budget_stops_after_the_first_epoch_past_it(data, tmp_path):
    state = train(data, tmp_path / "m.pt", MODEL, TrainSettings(epochs=50, max_minutes=1e-9, threads=1))
    assert state.epoch == 1 and last_path(tmp_path / "m.pt").exists()


def test_init_starts_from_given_weights_and_refuses_another_architecture(data, tmp_path):
    from calib.errors import InputError
    from studio.canonical.checkpoint import save_checkpoint

    torch.manual_seed(1)
    start = build_model(MODEL)
    save_checkpoint(tmp_path / "start.pt", start, MODEL)
    split = load_split(data, "train")
    everything = np.arange(len(split))
    s = TrainSettings(max_steps=1, batch_size=8, lr=1e-12, threads=1, flip=False)
    train(data, tmp_path / "m.pt", MODEL, s, init=tmp_path / "start.pt")
    model, _, _ = load_model(last_path(tmp_path / "m.pt"))
    loss = evaluate_loss(model, split, everything, "light", 16, "cpu")
    assert abs(loss - evaluate_loss(start, split, everything, "light", 16, "cpu")) < 1e-4
    other = ModelConfig(n=32, n_down=2, latent_kernel=5, base_channels=4, latent_channels=8)
    with pytest.raises(InputError, match="latent_kernel"):
        train(data, tmp_path / "o.pt", other, s, init=tmp_path / "start.pt")


def test_init_adds_zero_weighted_prior_channel_and_trains_with_it(data, tmp_path):
    from dataclasses import replace

    from studio.canonical.checkpoint import save_checkpoint
    from studio.canonical.prior import attach_priors

    torch.manual_seed(2)
    start = build_model(MODEL)
    save_checkpoint(tmp_path / "start.pt", start, MODEL)
    with_prior = replace(MODEL, in_channels=3, prior=True)
    s = TrainSettings(max_steps=1, batch_size=8, lr=1e-12, threads=1, flip=False)
    train(data, tmp_path / "p.pt", with_prior, s, init=tmp_path / "start.pt")
    model, cfg, _ = load_model(last_path(tmp_path / "p.pt"))
    assert cfg.prior and cfg.in_channels == 3
    split = load_split(data, "train")
    attach_priors(split, 1.3)
    everything = np.arange(len(split))
    plain = evaluate_loss(start, split, everything, "light", 16, "cpu")
    assert abs(evaluate_loss(model, split, everything, "light", 16, "cpu", prior=True) - plain) < 1e-4


def test_trains_on_two_datasets_together_and_refuses_another_frame(data, tmp_path):
    from dataclasses import replace

    from calib.errors import InputError
    from studio.canonical.checkpoint import read_checkpoint

    cfg = DatasetConfig(n=32, image_size=(96, 72), poses_per_character=2, views_per_pose=4, shard_size=16,
                        test_bodies=("b1",), test_motions=("m2",), seed=5, reshape_fraction=1.0)
    other = tmp_path / "other"
    generate_dataset(other, StandInSource(), cfg, n_train=16, n_test=1)
    state = train([data, other], tmp_path / "m.pt", MODEL, TrainSettings(max_steps=1, batch_size=8, threads=1))
    assert state.history[-1]["n_train"] + state.history[-1]["n_val"] == 32
    assert read_checkpoint(last_path(tmp_path / "m.pt"))["meta"]["data"] == [str(data), str(other)]
    padded = tmp_path / "padded"
    generate_dataset(padded, StandInSource(), replace(cfg, pad=1.5), n_train=16, n_test=1)
    with pytest.raises(InputError, match="pad"):
        train([data, padded], tmp_path / "m2.pt", MODEL, TrainSettings(max_steps=1, threads=1))


def test_dice_loss_is_zero_for_a_perfect_prediction_and_costs_a_missed_limb_more_than_l1():
    from studio.canonical.train import loss_of

    y = -torch.ones(1, 1, 32, 32)
    y[..., 4:28, 12:20] = 1.0   # a body
    y[..., 10:12, 20:30] = 1.0  # a thin arm
    assert float(loss_of(y.clone(), y, "l1+dice")) < 1e-3
    missed = y.clone()
    missed[..., 10:12, 20:30] = -1.0
    l1 = float(loss_of(missed, y, "l1"))
    assert float(loss_of(missed, y, "l1+dice")) > 1.5 * l1  # the Dice term adds half again for the arm


def test_cosine_schedule_and_its_checks():
    from calib.errors import InputError
    from studio.canonical.train import scheduled_lr

    s = TrainSettings(lr=1e-3, max_steps=100, schedule="cosine")
    assert scheduled_lr(s, 0) == pytest.approx(1e-3)
    assert scheduled_lr(s, 50) == pytest.approx(5e-4)
    assert scheduled_lr(s, 100) == pytest.approx(0.0, abs=1e-12)
    assert scheduled_lr(TrainSettings(lr=1e-3), 70) == 1e-3
    with pytest.raises(InputError, match="max-steps"):
        TrainSettings(schedule="cosine")
    with pytest.raises(InputError, match="--loss"):
        TrainSettings(loss="l2")


def test_trains_with_dice_and_cosine(data, tmp_path):
    state = train(data, tmp_path / "m.pt", MODEL, TrainSettings(max_steps=2, batch_size=8, threads=1, loss="l1+dice",
                                                                 schedule="cosine"))
    assert state.step == 2 and np.isfinite(state.history[-1]["train_l1"])
    assert 0.0 <= state.history[-1]["val_iou"] <= 1.0 or np.isnan(state.history[-1]["val_iou"])


def test_the_dice_weight_scales_the_dice_term():
    from calib.errors import InputError
    from studio.canonical.train import loss_of

    y = -torch.ones(1, 1, 8, 8)
    y[..., 2:6, 3:5] = 1.0
    missed = -torch.ones_like(y)
    l1 = float(loss_of(missed, y, "l1"))
    half, two = (float(loss_of(missed, y, "l1+dice", w)) - l1 for w in (0.5, 2.0))
    assert two == pytest.approx(4 * half)
    with pytest.raises(InputError, match="dice-weight"):
        TrainSettings(loss="l1+dice", dice_weight=0.0)


def test_the_iou_aware_loss_picks_its_epochs_by_the_validation_iou():
    from studio.canonical.train import TrainState, _update_state, selection_score

    assert selection_score("l1", 0.09, 0.6) == 0.09
    assert selection_score("l1+dice", 0.09, 0.6) == pytest.approx(0.4)
    state = TrainState()
    for epoch, (l1, v_iou) in enumerate([(0.090, 0.60), (0.085, 0.59), (0.088, 0.62)]):  # L1 would pick epoch 1
        state.epoch = epoch
        _update_state(state, selection_score("l1+dice", l1, v_iou), 0.1, 1.0, 0.01, val_l1=l1)
    assert state.best_epoch == 2 and state.history[1]["val_l1"] == 0.085
    assert state.history[2]["val_score"] == pytest.approx(0.38)
