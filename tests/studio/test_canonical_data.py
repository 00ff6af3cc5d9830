"""Tests for studio.canonical.data: loading dataset splits (load_split) and joining them (concat_splits)."""

from dataclasses import replace

import numpy as np
import pytest

from calib.errors import InputError
from studio.canonical.data import concat_splits, load_split
from studio.synth.dataset import generate_dataset
from tests.studio.standin import StandInSource, make_tiny_dataset, tiny_dataset_config

CFG = tiny_dataset_config()


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return make_tiny_dataset(tmp_path_factory.mktemp("ds"))


def test_concat_splits_keeps_shards_distinct_and_remaps_bodies(dataset, tmp_path):
    other = tmp_path / "other"  # the same bodies listed in another order: b1 held out of train
    generate_dataset(other, StandInSource(), CFG, n_train=8, n_test=8)
    a, b = load_split(dataset, "train"), load_split(other, "train")
    b.bodies = b.bodies[::-1]  # as if the other dataset listed them differently
    both = concat_splits([a, b])
    assert len(both) == len(a) + len(b) and both.n == a.n
    assert len(set(both.arrays["shard"])) == len(set(a.arrays["shard"])) + len(set(b.arrays["shard"]))
    names = np.asarray(both.bodies)[both.arrays["body"]]
    np.testing.assert_array_equal(names[len(a):], np.asarray(b.bodies)[b.arrays["body"]])
    np.testing.assert_array_equal(both.masks("shadow", np.arange(len(a), len(both))),
                                  b.masks("shadow", np.arange(len(b))))


def test_concat_splits_refuses_different_sizes(dataset, tmp_path):
    big = tmp_path / "big"
    generate_dataset(big, StandInSource(), replace(CFG, n=64), n_train=8, n_test=8)
    with pytest.raises(InputError, match="N = 64"):
        concat_splits([load_split(dataset, "train"), load_split(big, "train")])


def test_a_dataset_made_before_reshaping_loads_with_variant_zero(tmp_path):
    out = tmp_path / "old"
    generate_dataset(out, StandInSource(), CFG, n_train=8, n_test=8)
    shard = out / "train" / "shard_00000.npz"
    with np.load(shard) as z:
        arrays = {k: z[k] for k in z.files if k != "variant"}
    np.savez_compressed(shard, **arrays)
    split = load_split(out, "train")
    assert (split.arrays["variant"] == 0).all() and len(split.arrays["variant"]) == len(split)
