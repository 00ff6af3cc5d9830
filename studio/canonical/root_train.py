"""``studio train-root``: fit :mod:`studio.canonical.root_net` on ``studio synth dataset`` folders.

The entries must have been made with the estimated root (``--root estimated``, the default), at
N = 128 and pad 1.3: the net learns the true g (``g_true``) from the canonical mask on the
estimated frame. Validation holds out every 10th shard (:func:`studio.canonical.train.split_validation`);
the best epoch by the validation g error is kept. L1 loss, Adam, a cosine schedule, horizontal
flips (mask and lateral offset mirrored together).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from calib.errors import InputError
from calib.fileio import check_writable
from studio.canonical.data import Split, concat_splits, dataset_config, load_split
from studio.canonical.root_net import (POOL, ROOT_N, ROOT_PAD, RootNetConfig, build_root_net, offset_targets,
                                       pooled, predict_offsets, root_axes, save_root_net)
from studio.console import info, progress

UP = np.array([0.0, 0.0, 1.0])  # the datasets' world up (their floor is z = 0)
KEYS = ("canon", "g", "g_true", "h", "R", "t", "theta", "body", "motion")


@dataclass(frozen=True)
class RootTrainSettings:
    epochs: int = 20
    batch_size: int = 64
    lr: float = 1e-3
    seed: int = 0
    threads: int = 1
    val_fraction: float = 0.1


def split_arrays(split: Split, pool: int = POOL) -> dict[str, np.ndarray]:
    """A split's entries as the net's training arrays: ``x`` (K, 1, S, S) with S = 128 / ``pool``, ``s``
    (K, 2), ``y`` (K, 2) float32, and ``g``, ``g_true``, ``eye`` (K, 3) world, ``h`` (K,) to score the g error."""
    a = split.arrays
    side = ROOT_N // pool
    x = np.zeros((len(split), side, side), np.float32)
    for i in range(0, len(split), 4096):  # in chunks: the unpacked masks are 16 kB each
        idx = np.arange(i, min(i + 4096, len(split)))
        x[idx] = pooled(split.masks("canon", idx), pool)
    eye = -np.einsum("kji,kj->ki", a["R"], a["t"])          # camera centres: -R^T t
    g, h = a["g"].astype(float), a["h"].astype(float)
    center = g + 0.5 * h[:, None] * UP
    d = eye - center
    rise = d @ UP
    s = np.stack([np.arctan2(rise, np.linalg.norm(d - rise[:, None] * UP, axis=1)),
                  np.linalg.norm(d, axis=1) / h / 5.0], 1).astype(np.float32)
    return {"x": x[:, None], "s": s, "y": offset_targets(g, a["g_true"], h, eye, UP),
            "g": g, "g_true": a["g_true"].astype(float), "eye": eye, "h": h}


def g_errors_cm(arrays: dict, offsets) -> np.ndarray:
    """(K,) horizontal distances in cm between the true g and the estimate moved by ``offsets`` (K, 2)."""
    lateral, depth = root_axes(arrays["g"], arrays["eye"], UP)
    off = np.asarray(offsets, float)
    g = arrays["g"] + arrays["h"][:, None] * (off[:, :1] * lateral + off[:, 1:] * depth)
    d = g - arrays["g_true"]
    return 100 * np.linalg.norm(d - (d @ UP)[:, None] * UP, axis=1)


def load_root_data(data_roots) -> Split:
    """The train splits of ``data_roots`` as one split; one-line errors for a dataset of another kind."""
    splits = []
    for root in data_roots:
        cfg = dataset_config(root)
        if cfg.get("root", "estimated") != "estimated":
            raise InputError(f"{root}: was made with the {cfg['root']} root; the root net learns from "
                             "estimated-root datasets (studio synth dataset --root estimated)")
        if int(cfg["n"]) != ROOT_N or abs(float(cfg["pad"]) - ROOT_PAD) > 1e-9:
            raise InputError(f"{root}: N = {cfg['n']}, pad {cfg['pad']}; the root net reads N = {ROOT_N}, pad {ROOT_PAD}")
        splits.append(load_split(root, "train", KEYS))
    return concat_splits(splits)


def _epoch(model, opt, sched, data, steps: int, batch: int, gen):
    """One pass of ``steps`` batches over ``data`` = (x, s, y) tensors, with random horizontal flips (the
    mask mirrored and the lateral offset negated together); returns the last batch's L1 loss."""
    import torch

    x, s, y = data
    perm = torch.randperm(len(x), generator=gen)
    for b in range(steps):
        i = perm[b * batch:(b + 1) * batch]
        xb, yb = x[i], y[i].clone()
        flip = torch.rand(len(i), generator=gen) < 0.5
        xb = torch.where(flip[:, None, None, None], xb.flip(-1), xb)
        yb[flip, 0] = -yb[flip, 0]
        loss = (model(xb, s[i]) - yb).abs().mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
    return loss


def fit_root_net(data_roots, out, settings: RootTrainSettings = RootTrainSettings(),
                 cfg: RootNetConfig = RootNetConfig(), force: bool = False) -> dict:
    """Train the root net on ``data_roots`` and write the best epoch to ``out``; returns its history."""
    import torch

    from studio.canonical.train import split_validation

    check_writable(Path(out), force)
    torch.set_num_threads(max(1, settings.threads))
    torch.manual_seed(settings.seed)
    split = load_root_data(data_roots)
    tr, va = split_validation(split.arrays["shard"], settings.val_fraction)
    if len(tr) == 0 or len(va) == 0:
        raise InputError(f"{', '.join(map(str, data_roots))}: too few shards to hold out validation ones")
    arr = split_arrays(split, cfg.pool)
    x, s, y = (torch.from_numpy(arr[k][tr]) for k in ("x", "s", "y"))
    val = {k: v[va] for k, v in arr.items()}
    base = float(g_errors_cm(val, np.zeros((len(va), 2))).mean())
    info(f"root net: {len(tr)} training and {len(va)} validation entries; the estimated root is "
         f"{base:.1f} cm from the truth on the validation ones")
    model = build_root_net(cfg)
    opt = torch.optim.Adam(model.parameters(), settings.lr)
    per_epoch = max(1, len(tr) // settings.batch_size)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, settings.epochs * per_epoch)
    gen = torch.Generator().manual_seed(settings.seed)
    history, best = [], (np.inf, -1)
    for epoch in progress(range(settings.epochs), total=settings.epochs, description="root net"):
        loss = _epoch(model, opt, sched, (x, s, y), per_epoch, settings.batch_size, gen)
        err = float(g_errors_cm(val, predict_offsets(model, val["x"], val["s"])).mean())
        history.append({"epoch": epoch, "train_l1": float(loss.detach()), "val_g_err_cm": err})
        if err < best[0]:
            best = (err, epoch)
            meta = {"data": [str(r) for r in data_roots], "settings": settings.__dict__, "epoch": epoch,
                    "val_g_err_cm": err, "val_g_err_cm_estimated": base, "entries": {"train": len(tr), "val": len(va)}}
            save_root_net(out, model, cfg, meta)
    info(f"root net: best validation g error {best[0]:.1f} cm (epoch {best[1]}, the estimate: {base:.1f} cm); "
         f"wrote {out}")
    return {"history": history, "best_epoch": best[1], "val_g_err_cm": best[0], "val_g_err_cm_estimated": base}
