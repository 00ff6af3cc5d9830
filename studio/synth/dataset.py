"""Training data for the canonical CNN: ``studio synth dataset OUT --n N``.

Each entry is one posed body seen by one camera under one point light (paper App. C):
camera and light at a horizontal radius of 2-5 m from the hip and a height of
1.75-3.5 m, shadow directions theta stratified over 0-180 deg, samples whose
canonical mask or shadow is cut off dropped. g and h come from the image mask (as at
run time, :func:`studio.canonical.canonicalize.estimate_subject`) and the target is
the true mesh's canonical shadow on *that* frame. With ``root="true"`` (the paper's
protocol, whose dataset centres each subject at a known position) the canonical frame is
the subject's true g and h instead.

The dataset's layout on disk, and its loading, are :mod:`studio.canonical.data`.
Shard i of a split is generated from
its own seed (SeedSequence(seed, split, i)), so shards are reproducible one by one
and an interrupted run resumes at the first missing shard.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from calib.camera import Camera
from calib.errors import InputError
from calib.fileio import atomic_path, write_json_atomic
from calib.plane import Plane
from calib.virtual import CanonicalFrame
from recon.diagnose import touches_border
from recon.raster import rasterize_silhouette
from studio.canonical.canonicalize import canonical_mask
from studio.canonical.root_net import subject_from_mask
from studio.canonical.data import DATASET_VERSION, SPLIT_CODES, pack_entries, shard_path
from studio.canonical.illumination import illumination_channels, light_geometry
from studio.canonical.light_sampling import appc_lights
from studio.console import info, progress
from studio.synth.makehuman import MakeHumanCharacter, body_ids, body_params, motion_names
from studio.synth.makehuman.proportions import sample_proportions
from studio.synth.sequence import subject_truth



class PosedCharacter(Protocol):
    faces: np.ndarray
    n_frames: int

    def pose(self, frame: float, rng: np.random.Generator) -> np.ndarray:
        """(V, 3) float, world vertices at a (fractional) ``frame`` with a small random perturbation."""
        ...


class CharacterSource(Protocol):
    """Where bodies and motions come from (MakeHuman for the real data, stand-ins in tests)."""

    def body_ids(self) -> list[str]: ...

    def motion_names(self) -> list[str]: ...

    def character(self, body_id: str, motion: str, variant: int = 0) -> PosedCharacter:
        """``variant`` 0: the body as catalogued; otherwise a seed for reshaped proportions."""
        ...


class MakeHumanSource:
    """Bodies and motions from :mod:`studio.synth.makehuman` (characters cached, ~10 MB each)."""

    def __init__(self, cache_size: int = 16, perturb_deg: float = 4.0):
        import functools

        self._make = functools.lru_cache(maxsize=cache_size)(self._build)
        self.perturb_deg = perturb_deg

    def body_ids(self) -> list[str]:
        return list(body_ids())

    def motion_names(self) -> list[str]:
        return list(motion_names())

    def _build(self, body_id: str, motion: str, variant: int):
        props = sample_proportions(np.random.default_rng(variant)) if variant else None
        return MakeHumanCharacter(body_params(body_id), motion, proportions=props)

    def character(self, body_id: str, motion: str, variant: int = 0) -> PosedCharacter:
        return _PerturbedPose(self._make(body_id, motion, variant), self.perturb_deg)


class _PerturbedPose:
    """A MakeHuman character posed at fractional frames with random joint perturbations."""

    def __init__(self, char, sigma_deg: float):
        self.char, self.sigma = char, sigma_deg
        self.faces, self.n_frames = char.faces, char.n_frames

    def pose(self, frame: float, rng: np.random.Generator) -> np.ndarray:
        return self.char.pose_vertices(frame, self.char.random_perturbation(rng, self.sigma))


@dataclass(frozen=True)
class DatasetConfig:
    """How a dataset is sampled (stored in dataset.json)."""

    n: int = 128
    pad: float = 1.3
    image_size: tuple[int, int] = (320, 240)
    radius: tuple[float, float] = (2.0, 5.0)
    height: tuple[float, float] = (1.75, 3.5)
    margin: tuple[float, float] = (1.1, 1.8)
    distortion_fraction: float = 0.5
    poses_per_character: int = 16
    views_per_pose: int = 4
    shard_size: int = 512
    seed: int = 0
    reshape_fraction: float = 0.0  # of characters with random part proportions (makehuman/proportions.py)
    test_bodies: tuple[str, ...] = ()
    test_motions: tuple[str, ...] = ("cmu_16_27_fastwalk_turn", "cmu_35_01_walk")
    root: str = "estimated"  # the canonical frame's g and h: "estimated" or "learned" from the mask, or "true"

    def to_dict(self) -> dict:
        return asdict(self)


# ----- one entry ---------------------------------------------------------------------
def sample_camera(rng, verts, hip, cfg: DatasetConfig, azimuth: float) -> Camera:
    """A camera on the App. C ring at ``azimuth`` looking at the hip, zoomed so the body fits.

    ``verts`` (V, 3) world; the field of view is chosen so the projected body spans
    1/margin of the image, with random radial distortion on a fraction of cameras.
    """
    C = appc_lights(rng, hip, azimuth=azimuth, radius=cfg.radius, height=cfg.height)[0]  # the lights' ring
    target = hip + rng.normal(0, 0.05, 3)
    w, h = cfg.image_size
    probe = Camera.look_at(C, target, K=[[1, 0, 0], [0, 1, 0], [0, 0, 1]], image_size=(w, h))
    pc = probe.to_cam(verts)
    xy = np.abs(pc[:, :2] / pc[:, 2:3]).max(axis=0)
    m = rng.uniform(*cfg.margin)
    f = min((w / 2) / (xy[0] * m), (h / 2) / (xy[1] * m))
    K = [[f, 0, (w - 1) / 2], [0, f, (h - 1) / 2], [0, 0, 1]]
    dist = np.zeros(5)
    if rng.random() < cfg.distortion_fraction:
        dist[0], dist[1] = rng.uniform(-0.12, 0.06), rng.uniform(-0.02, 0.02)
    return Camera.look_at(C, target, K=K, image_size=(w, h), dist=dist)


def make_entry(verts, faces, camera: Camera, light, cfg: DatasetConfig, truth=None) -> dict | None:
    """One training entry for ``verts`` (V, 3) world, ``faces`` (F, 3), or None if something is cut off.

    ``truth``: the pose's (g, h) from :func:`studio.synth.sequence.subject_truth`, when already known.
    """
    image = rasterize_silhouette(verts, faces, camera)
    return mask_entry(image, camera, verts, faces, light, cfg, truth)


def mask_entry(image, camera: Camera, verts, faces, light, cfg: DatasetConfig, truth=None,
               floor: Plane = Plane.floor()) -> dict | None:
    """One training entry from the (H, W) bool mask ``image`` of ``camera`` and the target mesh ``verts``
    (V, 3) world, ``faces`` (F, 3) (the true mesh; for ``studio adapt``, a visual hull), or None if the
    mask, the canonical mask or the shadow is cut off or empty. ``truth``: the subject's (g, h), default
    the mesh's own."""
    if image.sum() < 50 or touches_border(image):
        return None
    g_true, h_true = truth or subject_truth(verts, faces, floor)
    if cfg.root == "true":
        g, h = np.asarray(g_true, float), float(h_true)
    else:
        try:
            est = subject_from_mask(image, camera, floor, root=cfg.root)
        except InputError:
            return None
        g, h = est.g, est.h
    frame = CanonicalFrame(g, h, n=cfg.n, pad=cfg.pad, up=floor.normal)
    canon = canonical_mask(image, camera, frame) >= 0.5
    shadow = rasterize_silhouette(verts, faces, frame.camera(light))
    if touches_border(canon) or touches_border(shadow) or not shadow.any():
        return None
    geom = light_geometry(light, camera.center, frame.center)
    illum = illumination_channels(geom, cfg.n, "light")[0] >= 0.5
    return {"canon": canon, "shadow": shadow, "illum": illum, "image": image,
            "light": np.asarray(light, float), "K": camera.K, "R": camera.R, "t": camera.t,
            "dist": camera.dist, "g": g, "h": h,
            "g_true": g_true, "h_true": h_true, **geom.to_dict()}


# ----- shards --------------------------------------------------------------------------
def _hip(verts) -> np.ndarray:
    lo, hi = verts.min(axis=0), verts.max(axis=0)
    return np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2] + 0.53 * (hi[2] - lo[2])])


def _character_entries(rng, char, cfg: DatasetConfig, thetas) -> list[dict]:
    """Entries from one character, one per theta in ``thetas`` (degrees), views_per_pose per pose."""
    out = []
    faces = np.asarray(char.faces)
    per_pose = cfg.views_per_pose
    for p in range(0, len(thetas), per_pose):
        frame = rng.uniform(0, max(char.n_frames - 1, 0))
        verts = np.asarray(char.pose(frame, rng), float)
        hip = _hip(verts)
        truth = subject_truth(verts, faces, Plane.floor())
        for theta in thetas[p:p + per_pose]:
            for _attempt in range(4):
                az_c = rng.uniform(0, 2 * np.pi)
                camera = sample_camera(rng, verts, hip, cfg, az_c)
                az_l = az_c + np.radians(theta) * rng.choice([-1.0, 1.0])
                light = appc_lights(rng, hip, azimuth=az_l, radius=cfg.radius, height=cfg.height)[0]
                entry = make_entry(verts, faces, camera, light, cfg, truth)
                if entry is not None:
                    entry["frame"] = frame
                    out.append(entry)
                    break
    return out


def _draw_variant(rng, fraction: float) -> int:
    """0 (the catalogued body) or a proportions seed, for ``fraction`` of characters.

    Draws nothing when ``fraction`` is 0, so datasets made before reshaping stay reproducible.
    """
    if fraction <= 0 or rng.random() >= fraction:
        return 0
    return int(rng.integers(1, 2**62))


def generate_shard(source: CharacterSource, cfg: DatasetConfig, split: str, index: int,
                   bodies: list[str], motions: list[str], size: int) -> dict[str, np.ndarray]:
    """``size`` entries of ``split`` for shard ``index`` (reproducible from the seed) -> stacked arrays."""
    ss = np.random.SeedSequence([cfg.seed, SPLIT_CODES[split], index])
    rng = np.random.default_rng(ss)
    per_char = cfg.poses_per_character * cfg.views_per_pose
    entries: list[dict] = []
    while len(entries) < size:
        b, m = int(rng.integers(len(bodies))), int(rng.integers(len(motions)))
        variant = _draw_variant(rng, cfg.reshape_fraction)
        char = source.character(bodies[b], motions[m], variant)
        k = min(per_char, size - len(entries))
        thetas = 180.0 * (rng.permutation(k) + rng.random(k)) / k  # stratified over 0-180
        new = _character_entries(rng, char, cfg, thetas)
        for e in new:
            e["body"], e["motion"], e["variant"] = b, m, variant
        entries.extend(new)
    return pack_entries(entries[:size])



# ----- the whole dataset --------------------------------------------------------------------
def split_ids(ids: list[str], chosen: tuple[str, ...], every: int) -> tuple[list[str], list[str]]:
    """(train, test) ids: ``chosen`` go to test, or every ``every``-th id when none are chosen."""
    ids = sorted(ids)
    unknown = set(chosen) - set(ids)
    if unknown:
        raise InputError(f"dataset: unknown test ids {sorted(unknown)}; available: {ids}")
    test = [i for i in ids if i in chosen] if chosen else ids[every // 2::every]
    train = [i for i in ids if i not in test]
    if not train or not test:
        raise InputError(f"dataset: need ids for both splits, got train={train} test={test}")
    return train, test



def _write_shard(out: Path, source, cfg: DatasetConfig, desc: dict, split: str, index: int, size: int) -> int:
    """Generate and atomically write one shard (``source`` None: MakeHuman, for worker processes)."""
    d = desc["splits"][split]
    arrays = generate_shard(source or MakeHumanSource(), cfg, split, index, d["bodies"], d["motions"], size)
    with atomic_path(shard_path(out, split, index), force=True) as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **arrays)
    return size


def generate_dataset(out, source: CharacterSource, cfg: DatasetConfig, n_train: int, n_test: int,
                     force: bool = False, workers: int = 1) -> dict:
    """Write (or resume) a dataset of ``n_train`` + ``n_test`` entries to ``out``; return its description.

    ``workers`` > 1 generates shards in parallel processes (MakeHuman source only).
    """
    out = Path(out)
    bodies = split_ids(source.body_ids(), cfg.test_bodies, 5)
    motions = split_ids(source.motion_names(), cfg.test_motions, 3)
    desc = {"version": DATASET_VERSION, "config": cfg.to_dict(),
            "splits": {s: {"bodies": bodies[i], "motions": motions[i], "n": n}
                       for i, (s, n) in enumerate([("train", n_train), ("test", n_test)])}}
    meta = out / "dataset.json"
    if meta.exists() and not force:
        old = json.loads(meta.read_text())
        old_cfg = {**json.loads(json.dumps(DatasetConfig().to_dict())), **old["config"]}  # older fields
        if old_cfg != json.loads(json.dumps(desc["config"])) or old["splits"] != desc["splits"]:
            raise InputError(f"{meta}: a different dataset is already here (use --force to overwrite)")
        info(f"resuming the dataset in {out}")
    write_json_atomic(meta, desc)
    t0, made = time.perf_counter(), 0
    jobs = [(s, i, min(cfg.shard_size, d["n"] - i * cfg.shard_size))
            for s, d in desc["splits"].items() for i in range(-(-d["n"] // cfg.shard_size))]
    todo = [(s, i, k) for s, i, k in jobs if force or not shard_path(out, s, i).exists()]
    if workers > 1 and len(todo) > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(workers) as pool:
            futures = [pool.submit(_write_shard, out, None, cfg, desc, *job) for job in todo]
            for f in progress(futures, total=len(futures), description="dataset shards"):
                made += f.result()
    else:
        for job in progress(todo, total=len(todo), description="dataset shards"):
            made += _write_shard(out, source, cfg, desc, *job)
    dt = time.perf_counter() - t0
    if made:
        info(f"generated {made} entries in {dt:.1f} s ({made / dt:.1f} entries/s)")
    desc["entries_per_s"] = made / dt if made else None
    return desc


def run_synth_dataset(cfg) -> dict:
    """``studio synth dataset``: check ``cfg`` (the command's fields: out, n, n_test, size, image_size, pad,
    shard_size, seed, test_bodies, test_motions, reshape_fraction, workers, force), generate the MakeHuman
    dataset and print one line per split; returns the dataset description."""
    if not 0.0 <= cfg.reshape_fraction <= 1.0:
        raise InputError(f"synth dataset: --reshape-fraction {cfg.reshape_fraction} is outside [0, 1]")
    if cfg.n < 1 or cfg.size % 8 or len(cfg.image_size) != 2 or cfg.shard_size < 1:
        raise InputError("synth dataset: need --n >= 1, --size a multiple of 8, --image-size W H, "
                         "--shard-size >= 1")
    n_test = cfg.n // 10 if cfg.n_test < 0 else cfg.n_test
    dcfg = DatasetConfig(n=cfg.size, pad=cfg.pad, image_size=tuple(cfg.image_size), shard_size=cfg.shard_size,
                         seed=cfg.seed, reshape_fraction=cfg.reshape_fraction,
                         test_bodies=tuple(cfg.test_bodies), test_motions=tuple(cfg.test_motions), root=cfg.root)
    desc = generate_dataset(cfg.out, MakeHumanSource(), dcfg, cfg.n, max(n_test, 1), force=cfg.force,
                            workers=cfg.workers)
    for name, d in desc["splits"].items():
        info(f"{name}: {d['n']} entries, bodies {', '.join(d['bodies'])}; motions {', '.join(d['motions'])}")
    return desc
