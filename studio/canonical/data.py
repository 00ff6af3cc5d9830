"""The dataset format of the canonical CNN: shards on disk and splits in memory.

``studio synth dataset`` (:mod:`studio.synth.dataset`) writes datasets; training,
priors and evaluation read them through this module, so that canonical never imports
synth. Layout of a dataset folder OUT::

    OUT/dataset.json          config, bodies and motions per split, counts
    OUT/train/shard_00000.npz ...   OUT/test/shard_00000.npz ...

A shard holds K entries; masks are packed bits (``np.packbits`` along the last axis):
``canon`` (K, N, N/8), ``shadow`` (K, N, N/8), ``illum`` (K, N, N/8) (the "light"
channel), ``image`` (K, H, ceil(W/8)); and per entry ``light`` (3,) world, ``K`` (3, 3),
``R`` (3, 3), ``t`` (3,) (world -> camera), ``dist`` (5,), ``g``/``g_true`` (3,) world,
``h``/``h_true`` metres, ``longitude``, ``theta``, ``light_elevation``,
``camera_elevation``, ``light_distance``, ``camera_distance``, ``body``, ``motion``
(indices into the split's lists in dataset.json), ``variant`` (0, or the seed of the
body's reshaped proportions) and ``frame``; ``image_width`` is the masks' W.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from calib.camera import Camera
from calib.errors import InputError
from calib.virtual import CanonicalFrame
from studio.canonical.baseline_inflate import THICKNESS, inflated_shadow
from studio.console import progress

DATASET_VERSION = 1
SPLIT_CODES = {"train": 0, "test": 1}


def pack_entries(entries: list[dict]) -> dict[str, np.ndarray]:
    """A list of entry dicts -> shard arrays (masks as packed bits)."""
    out = {}
    for key in entries[0]:
        arr = np.stack([np.asarray(e[key]) for e in entries])
        out[key] = np.packbits(arr, axis=-1) if arr.dtype == bool else arr
    out["image_width"] = np.array(entries[0]["image"].shape[1])
    return out


def unpack_masks(packed, width: int) -> np.ndarray:
    """(..., H, ceil(W/8)) packed bits -> (..., H, W) bool."""
    return np.unpackbits(packed, axis=-1, count=width).astype(bool)


def shard_path(out: Path, split: str, index: int) -> Path:
    """The file of shard ``index`` of ``split`` in the dataset folder ``out``."""
    return out / split / f"shard_{index:05d}.npz"


@dataclass
class Split:
    """One split of a dataset, held in memory as packed bits (about 6 KB per entry at N = 128)."""

    root: Path
    name: str
    arrays: dict[str, np.ndarray] = field(default_factory=dict)
    bodies: list[str] = field(default_factory=list)
    motions: list[str] = field(default_factory=list)
    n: int = 128

    def __len__(self) -> int:
        return len(self.arrays["shard"])

    def masks(self, key: str, idx) -> np.ndarray:
        """(K, N, N) bool ``canon`` / ``shadow`` / ``illum`` masks of entries ``idx``."""
        return unpack_masks(self.arrays[key][idx], self.n)


def dataset_config(root) -> dict:
    """The sampling config stored in ``root/dataset.json`` (one-line error if it is not a dataset)."""
    meta = Path(root) / "dataset.json"
    if not meta.is_file():
        raise InputError(f"{root}: not a dataset (no dataset.json)")
    return json.loads(meta.read_text())["config"]


def load_split(root, split: str, keys: tuple[str, ...] | None = None) -> Split:
    """Read every shard of ``split`` under ``root`` (``keys`` limits which arrays are kept).

    ``arrays["shard"]`` (K,) gives each entry's shard index.
    """
    root = Path(root)
    meta = root / "dataset.json"
    if not meta.is_file():
        raise InputError(f"{root}: not a dataset (no dataset.json)")
    desc = json.loads(meta.read_text())
    if split not in desc["splits"]:
        raise InputError(f"{meta}: no split {split!r} (has {sorted(desc['splits'])})")
    shards = sorted((root / split).glob("shard_*.npz"))
    if not shards:
        raise InputError(f"{root / split}: no shards")
    parts: dict[str, list] = {}
    for p in shards:
        try:
            with np.load(p) as z:
                for k in z.files:
                    if keys is None or k in keys:
                        parts.setdefault(k, []).append(z[k])
                parts.setdefault("shard", []).append(np.full(len(z["theta"]), int(p.stem.split("_")[1])))
        except (OSError, ValueError) as e:
            raise InputError(f"{p}: unreadable shard ({e})") from None
    arrays = {k: (np.concatenate(v) if v[0].ndim else v[0]) for k, v in parts.items()}
    if "variant" not in arrays and (keys is None or "variant" in keys):  # made before reshaping existed
        arrays["variant"] = np.zeros(len(arrays["shard"]), np.int64)
    d = desc["splits"][split]
    return Split(root, split, arrays, d["bodies"], d["motions"], int(desc["config"]["n"]))


def concat_splits(splits: list[Split]) -> Split:
    """Several datasets' splits (same N) as one, e.g. natural and reshaped bodies together.

    Shard indices are offset so they stay distinct (validation holds out whole shards of
    each); ``body`` / ``motion`` indices are remapped onto the union of the splits' lists.
    """
    if len(splits) == 1:
        return splits[0]
    first = splits[0]
    bodies = sorted({b for s in splits for b in s.bodies})
    motions = sorted({m for s in splits for m in s.motions})
    parts: dict[str, list] = {}
    offset = 0
    for s in splits:
        if s.n != first.n:
            raise InputError(f"{s.root}: dataset is N = {s.n} but {first.root} is N = {first.n}")
        a = dict(s.arrays)
        a["shard"] = a["shard"] + offset
        offset = int(a["shard"].max()) + 1
        a["body"] = np.searchsorted(bodies, np.asarray(s.bodies)[a["body"]])
        a["motion"] = np.searchsorted(motions, np.asarray(s.motions)[a["motion"]])
        for k, v in a.items():
            parts.setdefault(k, []).append(v)
    arrays = {}
    for k, v in parts.items():
        if v[0].ndim == 0:
            if any(x != v[0] for x in v):
                raise InputError(f"datasets {[str(s.root) for s in splits]} differ in {k!r}; they cannot be combined")
            arrays[k] = v[0]
        elif any(x.shape[1:] != v[0].shape[1:] for x in v) or len(v) != len(splits):
            raise InputError(f"datasets {[str(s.root) for s in splits]} differ in {k!r} (image size or fields); "
                             "they cannot be combined")
        else:
            arrays[k] = np.concatenate(v)
    return Split(first.root, first.name, arrays, bodies, motions, first.n)


def entry_camera(split: Split, i: int) -> Camera:
    """The camera of entry ``i`` of ``split``."""
    a = split.arrays
    w = int(a["image_width"])
    h = a["image"].shape[1]
    return Camera(K=a["K"][i], R=a["R"][i], t=a["t"][i], dist=a["dist"][i], image_size=(w, h))


def entry_frame(split: Split, i: int, pad: float) -> CanonicalFrame:
    """The canonical frame of entry ``i`` (its estimated g and h, Z up, ``pad`` as in dataset.json)."""
    return CanonicalFrame(split.arrays["g"][i], float(split.arrays["h"][i]), n=split.n, pad=pad)


def inflated_split(split: Split, idx, pad: float, thickness: float | None = None) -> np.ndarray:
    """(K, N, N) float32 baseline (b) shadows (inflated silhouette) for entries ``idx`` (K,)."""
    canon = split.masks("canon", idx)
    out = []
    for j, i in enumerate(progress(idx, total=len(idx), description="baseline (b)")):
        out.append(inflated_shadow(canon[j], entry_camera(split, i).center, entry_frame(split, i, pad),
                                   split.arrays["light"][i], THICKNESS if thickness is None else thickness))
    return np.stack(out) if out else np.zeros((0, split.n, split.n), np.float32)
