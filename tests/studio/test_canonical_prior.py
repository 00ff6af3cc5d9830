import numpy as np

from studio.canonical.baseline_inflate import THICKNESS
from studio.canonical.prior import attach_priors, entry_priors
from studio.canonical.data import load_split
from studio.synth.dataset import DatasetConfig, generate_dataset
from tests.studio.standin import StandInSource


def _dataset(tmp_path):
    cfg = DatasetConfig(n=32, image_size=(96, 72), poses_per_character=2, views_per_pose=4, shard_size=8,
                        test_bodies=("b1",), test_motions=("m2",))
    generate_dataset(tmp_path / "ds", StandInSource(), cfg, n_train=16, n_test=1)
    return tmp_path / "ds"


def test_priors_are_cached_per_shard_and_reused(tmp_path):
    root = _dataset(tmp_path)
    split = load_split(root, "train")
    attach_priors(split, 1.3)
    caches = sorted((root / "train").glob("prior_*.npz"))
    assert len(caches) == len(np.unique(split.arrays["shard"]))
    direct = entry_priors(split, np.arange(len(split)), 1.3)
    assert np.array_equal(split.masks("prior", np.arange(len(split))), direct)
    assert direct.reshape(len(split), -1).any(axis=1).all()  # every entry casts a shadow
    stamps = [p.stat().st_mtime_ns for p in caches]
    again = load_split(root, "train")
    attach_priors(again, 1.3)
    assert [p.stat().st_mtime_ns for p in caches] == stamps  # read back, not recomputed
    assert np.array_equal(again.arrays["prior"], split.arrays["prior"])
    thicker = load_split(root, "train")
    attach_priors(thicker, 1.3, thickness=2 * THICKNESS)  # another thickness is remade
    assert [p.stat().st_mtime_ns for p in caches] != stamps
    assert len(load_split(root, "train")) == len(split)  # the caches are not taken for shards


def test_regenerated_shards_get_new_priors(tmp_path):
    root = _dataset(tmp_path)
    split = load_split(root, "train")
    attach_priors(split, 1.3)
    cache = sorted((root / "train").glob("prior_*.npz"))[0]
    stamp = cache.stat().st_mtime_ns
    changed = load_split(root, "train")
    changed.arrays["light"] = changed.arrays["light"] + [0.5, 0.0, 0.0]  # as if the shards were redrawn
    attach_priors(changed, 1.3)
    assert cache.stat().st_mtime_ns != stamp
    assert np.array_equal(changed.arrays["prior"], np.packbits(entry_priors(changed, np.arange(len(changed)), 1.3), axis=-1))
