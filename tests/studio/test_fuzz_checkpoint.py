"""Fuzzing the checkpoint loader (what ``studio process --checkpoint`` reads): damaged files, odd
configs and weights give a working :class:`ShadowPredictor` or one line of InputError."""

import io

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

torch = pytest.importorskip("torch")

from studio.canonical.checkpoint import save_checkpoint  # noqa: E402
from studio.canonical.model import ModelConfig, build_model  # noqa: E402
from studio.canonical.predict import ShadowPredictor  # noqa: E402
from tests.fuzzing import FUZZ, JSON, load_or_one_line, mutated  # noqa: E402

CFG = ModelConfig(n=16, n_down=1, latent_kernel=3, base_channels=2, latent_channels=4, n_transform=1)


class Good(tuple):
    """(file bytes, loaded dict) of a good checkpoint; short in hypothesis' reports."""

    def __repr__(self) -> str:
        return "Good(...)"


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    path = save_checkpoint(tmp_path_factory.mktemp("ckpt") / "m.pt", build_model(CFG), CFG, meta={"pad": 1.3})
    return Good((path.read_bytes(), torch.load(path, map_location="cpu", weights_only=False)))


def _check(path):
    p = load_or_one_line(ShadowPredictor, path, names=path)
    if p is not None:  # it loaded: it must also predict
        x = torch.zeros(1, p.cfg.in_channels, p.n, p.n)
        assert p.model(x).shape == (1, 1, p.n, p.n) and p.pad > 0


def _blob(good_blob, doc: dict) -> dict:
    """``doc`` (the checkpoint's JSON-like part, mutated) with the good weights, unless it replaced them."""
    blob = dict(doc)
    if blob.get("state_dict") == "weights":
        blob["state_dict"] = good_blob["state_dict"]
    return blob


@FUZZ
@given(data=st.data())
def test_mutated_checkpoint_dicts_load_or_say_why_on_one_line(tmp_path, good, data):
    _, good_blob = good
    doc = data.draw(mutated({**{k: v for k, v in good_blob.items() if k != "state_dict"}, "state_dict": "weights"}))
    path = tmp_path / "m.pt"
    torch.save(_blob(good_blob, doc), path)
    _check(path)


@FUZZ
@given(key=st.integers(0, 20), value=JSON | st.sampled_from(["zeros", "wrong shape", "drop"]))
def test_damaged_weights_load_or_say_why_on_one_line(tmp_path, good, key, value):
    _, good_blob = good
    state = dict(good_blob["state_dict"])
    name = sorted(state)[key % len(state)]
    if value == "drop":
        del state[name]
    else:
        made = {"zeros": torch.zeros_like(state[name]), "wrong shape": torch.zeros(3, 1)}
        state[name] = made.get(value, value) if isinstance(value, str) else value
    path = tmp_path / "m.pt"
    torch.save({**good_blob, "state_dict": state}, path)
    _check(path)


@FUZZ
@given(cut=st.integers(0, 4000), flips=st.lists(st.tuples(st.integers(0, 10**6), st.integers(1, 255)), max_size=4),
       tail=st.binary(max_size=16))
def test_truncated_or_flipped_files_load_or_say_why_on_one_line(tmp_path, good, cut, flips, tail):
    raw = bytearray(good[0])
    for at, x in flips:
        raw[at % len(raw)] ^= x
    path = tmp_path / "m.pt"
    path.write_bytes(bytes(raw[: len(raw) - cut]) + tail)
    _check(path)


def test_any_pickle_of_plain_data_is_one_line(tmp_path):
    path = tmp_path / "m.pt"
    for obj in (None, [1, 2], {"format": "studio-shadow-cnn"}, np.zeros(3), "text"):
        buf = io.BytesIO()
        torch.save(obj, buf)
        path.write_bytes(buf.getvalue())
        assert load_or_one_line(ShadowPredictor, path, names=path) is None
