import json

import numpy as np
import pytest

from calib.errors import InputError
from studio.canonical.data import load_split, unpack_masks
from studio.synth.dataset import DatasetConfig, generate_dataset, generate_shard
from tests.studio.standin import StandInSource, make_tiny_dataset, tiny_dataset_config

CFG = tiny_dataset_config()


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return make_tiny_dataset(tmp_path_factory.mktemp("ds"))


def test_layout_and_entries(dataset):
    desc = json.loads((dataset / "dataset.json").read_text())
    assert desc["splits"]["train"]["n"] == 16 and len(list((dataset / "train").glob("*.npz"))) == 2
    split = load_split(dataset, "train")
    assert len(split) == 16
    canon, shadow = split.masks("canon", np.arange(16)), split.masks("shadow", np.arange(16))
    assert canon.shape == shadow.shape == (16, 32, 32)
    for m in (canon, shadow):  # nothing cut off at the texture border, nothing empty
        assert not (m[:, 0].any() or m[:, -1].any() or m[:, :, 0].any() or m[:, :, -1].any())
        assert m.reshape(16, -1).any(axis=1).all()
    image = unpack_masks(split.arrays["image"], int(split.arrays["image_width"]))
    assert image.shape == (16, 72, 96) and image.reshape(16, -1).any(axis=1).all()
    assert split.arrays["theta"].min() >= 0 and split.arrays["theta"].max() <= 180
    for key in ("K", "R", "t", "dist", "light", "g", "h", "body", "motion", "frame", "longitude"):
        assert len(split.arrays[key]) == 16


def test_train_and_test_differ_in_bodies_and_motions(dataset):
    desc = json.loads((dataset / "dataset.json").read_text())["splits"]
    assert desc["test"]["bodies"] == ["b1"] and desc["test"]["motions"] == ["m2"]
    assert not set(desc["train"]["bodies"]) & set(desc["test"]["bodies"])
    assert not set(desc["train"]["motions"]) & set(desc["test"]["motions"])


def test_shards_are_reproducible_and_thetas_spread():
    a = generate_shard(StandInSource(), CFG, "train", 3, ["b0"], ["m0"], 8)
    b = generate_shard(StandInSource(), CFG, "train", 3, ["b0"], ["m0"], 8)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])
    counts = np.histogram(a["theta"], bins=4, range=(0, 180))[0]
    assert counts.min() >= 1  # stratified over 0-180 degrees


def test_resume_keeps_existing_shards_and_refuses_a_different_config(dataset):
    shard = dataset / "train" / "shard_00000.npz"
    before = shard.stat().st_mtime_ns
    generate_dataset(dataset, StandInSource(), CFG, n_train=16, n_test=8)
    assert shard.stat().st_mtime_ns == before
    with pytest.raises(InputError, match="different dataset"):
        generate_dataset(dataset, StandInSource(), DatasetConfig(n=64, test_bodies=("b1",), test_motions=("m2",)),
                         n_train=16, n_test=8)


def test_unknown_test_ids_are_refused(tmp_path):
    with pytest.raises(InputError, match="unknown test ids"):
        generate_dataset(tmp_path, StandInSource(), DatasetConfig(test_bodies=("nobody",)), 8, 8)


def test_synth_dataset_command_with_makehuman_bodies(tmp_path):
    from studio.cli import main

    out = tmp_path / "mh"
    args = ["synth", "dataset", str(out), "--n", "4", "--n-test", "4", "--shard-size", "4", "--size", "32",
            "--image-size", "96", "72"]
    assert main(args) == 0
    desc = json.loads((out / "dataset.json").read_text())["splits"]
    assert len(desc["train"]["bodies"]) >= 20 and "cmu_35_01_walk" in desc["test"]["motions"]
    test = load_split(out, "test")
    assert len(test) == 4 and set(test.arrays["body"]) <= set(range(len(desc["test"]["bodies"])))
    assert main(args[:3] + ["--n", "8"]) == 1  # a different dataset is already there: one-line error


class RecordingSource(StandInSource):
    def __init__(self):
        super().__init__()
        self.variants = []

    def character(self, body_id, motion, variant=0):
        self.variants.append(variant)
        return super().character(body_id, motion, variant)


@pytest.mark.parametrize("fraction", [0.0, 1.0])
def test_reshaped_characters_get_a_variant_seed(fraction):
    from dataclasses import replace

    source = RecordingSource()
    a = generate_shard(source, replace(CFG, reshape_fraction=fraction), "train", 0, ["b0"], ["m0"], 8)
    assert (a["variant"] != 0).all() == (fraction == 1.0) and (a["variant"] == 0).all() == (fraction == 0.0)
    assert set(source.variants) == set(a["variant"].tolist())


def test_resume_accepts_a_dataset_written_before_a_config_field_existed(dataset):
    meta = dataset / "dataset.json"
    desc = json.loads(meta.read_text())
    del desc["config"]["reshape_fraction"]
    meta.write_text(json.dumps(desc))
    generate_dataset(dataset, StandInSource(), CFG, n_train=16, n_test=8)  # resumes, no error


def test_the_true_root_protocol_centres_each_entry_on_the_true_subject(tmp_path):
    """--root true: the paper's protocol; the canonical frame is the true g and h, and eval says so
    (and refuses to score it as the other protocol)."""
    from dataclasses import replace

    from studio.bench.eval_split import dataset_root

    generate_dataset(tmp_path, StandInSource(), replace(CFG, root="true"), n_train=8, n_test=8)
    split = load_split(tmp_path, "test")
    np.testing.assert_allclose(split.arrays["g"], split.arrays["g_true"])
    np.testing.assert_allclose(split.arrays["h"], split.arrays["h_true"])
    assert dataset_root(tmp_path) == "true" and dataset_root(tmp_path, "true") == "true"
    with pytest.raises(InputError, match="made with the true root.*--root estimated"):
        dataset_root(tmp_path, "estimated")
