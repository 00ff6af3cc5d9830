"""``studio adapt SEQ_DIR --out adapted.pt``: fine-tune the CNN on a performer's own multi-camera take.

In a studio the performer is filmed by many calibrated cameras, and the visual hull gives true
canonical shadows of that very performer for any light. So:

1. The hull of every frame (:func:`studio.pipeline.hull_stage.run_hull_stage`), internal world.
2. Every camera's mask is an input, canonicalised on its own g and h exactly as at run time
   (:func:`studio.synth.dataset.mask_entry`); the target is the hull's canonical shadow on that
   frame for ``lights`` random paper App. C lights around the hull's g (many lights per view).
3. The entries are written as a dataset (:mod:`studio.canonical.data`) beside the output,
   ``<out stem>.data/``, one shard per frame, so validation holds out whole frames (every 10th
   shard, :func:`studio.canonical.train.split_validation`).
4. :func:`studio.canonical.train.train` fine-tunes from the checkpoint (default: the shipped
   weights) with early stopping on the held-out frames and a time budget; ``OUT`` is the best
   validation checkpoint. The epoch's progress bar shows the last validation IoU.

``studio process --checkpoint adapted.pt`` then runs it from one camera.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from calib.errors import InputError
from calib.fileio import atomic_path, check_writable, write_json_atomic
from calib.virtual import DEFAULT_PAD
from studio.canonical.data import DATASET_VERSION, pack_entries, shard_path
from studio.canonical.light_sampling import appc_lights
from studio.console import info, progress
from studio.pipeline.hull_stage import HullConfig, HullFrame, run_hull_stage
from studio.pipeline.pool import FramePool
from studio.pipeline.scene import Scene, SceneRequest, build_scene

MIN_FRAMES = 4  # fewer cannot hold a frame out for validation and still train
EPOCH_ENTRIES = 1920  # entries per epoch (120 batches of 16: about 45 s here), so the budget and patience bite often


@dataclass
class AdaptOptions:
    """What ``studio adapt`` does; help texts in :class:`studio.commands.adapt.AdaptConfig`."""

    seq_dir: Path
    out: Path
    cameras: Path | None = None
    inputs: list[str] | None = None
    checkpoint: Path | None = None
    minutes: float = 8.0
    frames: list[int] | None = None
    lights: int = 6
    resolution: int = 96
    lr: float = 5e-5
    batch_size: int = 16
    seed: int = 0
    workers: int = 0
    threads: int = 2
    force: bool = False


def view_entries(scene: Scene, hf: HullFrame, names: list[str], n_lights: int, cfg, rng) -> list[dict]:
    """Frame ``hf.frame``'s entries: every camera in ``names`` under ``n_lights`` App. C lights each
    (views whose mask, canonical mask or shadow is cut off are left out)."""
    from studio.synth.dataset import mask_entry

    mesh = hf.mesh
    out = []
    for name in names:
        mask = scene.seq.mask(name, hf.frame)
        cam = scene.seq.rig[name]
        for light in appc_lights(rng, hf.g, n=n_lights, floor=scene.floor):
            e = mask_entry(mask, cam, mesh.vertices, mesh.faces, light, cfg, truth=(hf.g, hf.h), floor=scene.floor)
            if e is not None:
                e.update(frame=hf.frame, body=0, motion=0, variant=0)
                out.append(e)
    return out


def write_take(root: Path, scene: Scene, hulls: dict[int, HullFrame], names: list[str], n_lights: int,
               n: int, pad: float, seed: int, subject_root: str = "estimated") -> int:
    """The take's entries as a dataset in ``root`` (one train shard per frame), canonicalised by the
    root definition ``subject_root`` ("estimated" or "learned": the base model's); returns the entry count."""
    from studio.synth.dataset import DatasetConfig

    cfg = DatasetConfig(n=n, pad=pad, image_size=tuple(scene.seq.rig[names[0]].image_size), seed=seed,
                        root=subject_root)
    total = 0
    for i, (f, hf) in enumerate(progress(sorted(hulls.items()), total=len(hulls), description="hull shadows per view")):
        entries = view_entries(scene, hf, names, n_lights, cfg, np.random.default_rng([seed, f]))
        if not entries:
            continue
        with atomic_path(shard_path(root, "train", i), force=True) as tmp:
            with open(tmp, "wb") as fh:
                np.savez_compressed(fh, **pack_entries(entries))
        total += len(entries)
    if not total:
        raise InputError(f"{scene.seq.root}: no view gave a training entry (every mask or shadow is cut off)")
    write_json_atomic(root / "dataset.json", {
        "version": DATASET_VERSION, "config": {**cfg.to_dict(), "source": "studio adapt",
                                               "sequence": str(scene.seq.root), "lights_per_view": n_lights},
        "splits": {"train": {"bodies": [scene.seq.root.name], "motions": ["take"], "n": total}}}, force=True)
    return total


def run_adapt(opts: AdaptOptions):
    """Build the take's entries and fine-tune (module docstring); returns the training state."""
    from studio.canonical.checkpoint import read_checkpoint
    from studio.canonical.predict import DEFAULT_WEIGHTS, runtime_root, stored_pad
    from studio.canonical.train import TrainSettings, train

    t0 = time.perf_counter()
    out = check_writable(opts.out, opts.force)
    base = Path(opts.checkpoint or DEFAULT_WEIGHTS)
    blob = read_checkpoint(base)
    cfg, pad = blob["config"], stored_pad(blob, base, DEFAULT_PAD)
    subject_root = runtime_root(blob, base)
    scene = build_scene(SceneRequest(seq_dir=opts.seq_dir, cameras=opts.cameras, frames=opts.frames))
    names = list(opts.inputs or scene.seq.names)
    for name in names:
        scene.seq.camera(name)  # one line naming an unknown camera
    if len(scene.frames) < MIN_FRAMES:
        raise InputError(f"{opts.seq_dir}: {len(scene.frames)} frame(s); adapting needs at least {MIN_FRAMES} "
                         "(every 10th is held out to validate on)")
    hulls = run_hull_stage(scene, HullConfig(resolution=opts.resolution, texture_size=cfg.n), None,
                           FramePool(opts.workers)).frames
    data = out.with_name(out.stem + ".data")
    n = write_take(data, scene, hulls, names, opts.lights, cfg.n, pad, opts.seed, subject_root)
    info(f"adapt: {n} entries from {len(hulls)} frames x {len(names)} cameras x {opts.lights} lights "
         f"({time.perf_counter() - t0:.0f} s); fine-tuning {base.name} for at most {opts.minutes:g} min")
    left = round(max(0.5, opts.minutes - (time.perf_counter() - t0) / 60), 1)
    settings = TrainSettings(epochs=1000, batch_size=opts.batch_size, lr=opts.lr, patience=3, max_minutes=left,
                             epoch_size=min(n, EPOCH_ENTRIES), reload=False, seed=opts.seed, threads=opts.threads)
    state = train(data, out, cfg, settings, init=base)
    best = state.history[state.best_epoch] if state.best_epoch >= 0 else {}
    info(f"adapt: wrote {out} (epoch {state.best_epoch}: validation IoU {best.get('val_iou', float('nan')):.3f} on "
         f"the held-out frames) in {(time.perf_counter() - t0) / 60:.1f} min; use it with "
         f"studio process --checkpoint {out}")
    return state
