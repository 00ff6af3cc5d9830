"""Training the canonical shadow CNN: L1 loss (or L1 plus soft Dice), Adam (constant or cosine learning
rate), 10% validation, early stopping, resume.

Every epoch writes ``<out>`` (the best weights so far, small, for shipping) and
``<out stem>.last.pt`` (weights, optimizer, history: what ``--resume`` continues from).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from calib.errors import InputError
from calib.fileio import check_writable
from reports.metrics import defined_mean, iou
from studio.canonical.checkpoint import describe_difference, read_checkpoint, save_checkpoint
from studio.canonical.data import concat_splits, dataset_config, load_split
from studio.canonical.inputs import batch_inputs
from studio.canonical.model import ModelConfig, build_model
from studio.canonical.prior import attach_priors
from studio.console import info, progress


LOSSES = ("l1", "l1+dice")
SCHEDULES = ("constant", "cosine")
DICE_WEIGHT = 0.5  # the default weight of the soft Dice term beside L1 (L1 is on [-1, 1] targets)
SCORE_NAMES = {"l1": "val L1", "l1+dice": "1 - val IoU"}  # what selects the best epoch (selection_score)


@dataclass
class TrainSettings:
    """Optimisation settings (the architecture is a :class:`ModelConfig`)."""

    epochs: int = 60
    batch_size: int = 16
    lr: float = 1e-4
    patience: int = 5
    min_rel_improvement: float = 0.01
    val_fraction: float = 0.1
    max_train: int = 0          # use at most this many training entries (0 = all)
    max_steps: int = 0          # stop after this many optimiser steps in total (0 = no limit)
    max_minutes: float = 0.0    # stop after the first epoch that ends past this wall time (0 = no limit)
    epoch_size: int = 0         # entries per epoch, a fresh random subset each time (0 = all)
    flip: bool = True
    reload: bool = True         # re-read the shards every epoch (a dataset still being generated grows)
    seed: int = 0
    device: str = "cpu"
    threads: int = 2
    loss: str = "l1"            # "l1", or "l1+dice": plus dice_weight x soft Dice loss on the occupancy
    dice_weight: float = DICE_WEIGHT  # the soft Dice term's weight beside L1
    schedule: str = "constant"  # "constant", or "cosine": lr * (1 + cos(pi * step / max_steps)) / 2

    def __post_init__(self):
        if self.loss not in LOSSES:
            raise InputError(f"train: --loss must be one of {', '.join(LOSSES)}, got {self.loss!r}")
        if self.schedule not in SCHEDULES:
            raise InputError(f"train: --schedule must be one of {', '.join(SCHEDULES)}, got {self.schedule!r}")
        if not 0 < self.dice_weight <= 100:
            raise InputError(f"train: --dice-weight must be in (0, 100], got {self.dice_weight}")
        if self.schedule == "cosine" and self.max_steps <= 0:
            raise InputError("train: --schedule cosine needs --max-steps (the length of the cosine)")



def loss_of(pred, target, kind: str = "l1", dice_weight: float = DICE_WEIGHT):
    """The training loss of (B, 1, N, N) network outputs ``pred`` against targets in [-1, 1]: the mean L1,
    plus for ``l1+dice`` ``dice_weight`` times the soft Dice loss 1 - 2|P Y| / (|P| + |Y|) on the
    occupancies (the mean over the batch; an IoU-aware term that L1 lacks: a thin limb costs L1
    little, and Dice much)."""
    import torch

    l1 = torch.abs(pred - target).mean()
    if kind == "l1":
        return l1
    p, y = (pred.clamp(-1, 1) + 1) / 2, (target + 1) / 2
    inter = (p * y).sum(dim=(1, 2, 3))
    soft_dice = 1 - (2 * inter + 1.0) / (p.sum(dim=(1, 2, 3)) + y.sum(dim=(1, 2, 3)) + 1.0)
    return l1 + dice_weight * soft_dice.mean()


def scheduled_lr(s: TrainSettings, step: int) -> float:
    """The learning rate at optimiser step ``step``."""
    if s.schedule == "cosine":
        return s.lr * 0.5 * (1 + math.cos(math.pi * min(step, s.max_steps) / s.max_steps))
    return s.lr


@dataclass
class TrainState:
    epoch: int = 0
    step: int = 0
    best_val: float = math.inf
    best_epoch: int = -1
    bad_epochs: int = 0
    history: list = field(default_factory=list)


def last_path(out) -> Path:
    out = Path(out)
    return out.with_name(out.stem + ".last.pt")


def split_validation(shard, fraction: float) -> tuple[np.ndarray, np.ndarray]:
    """(train indices, validation indices) from entries' shard indices ``shard`` (K,).

    Whole shards are held out (every round(1 / fraction)-th, starting with shard 0), so
    the views of one pose never straddle the split and the split stays the same while
    a dataset is still being generated. With a single shard, a tenth of its entries.
    """
    shard = np.asarray(shard)
    if len(np.unique(shard)) == 1:
        k = max(1, int(round(len(shard) * fraction))) if len(shard) > 1 else 0
        return np.arange(k, len(shard)), np.arange(k)
    every = max(1, int(round(1 / fraction)))
    val = shard % every == 0
    return np.flatnonzero(~val), np.flatnonzero(val)


def _torch_setup(s: TrainSettings):
    import torch

    torch.set_num_threads(max(1, s.threads))
    if s.device.startswith("cuda") and not torch.cuda.is_available():
        raise InputError("--device cuda: no CUDA GPU is available here (torch.cuda.is_available() is False)")
    torch.manual_seed(s.seed)
    return torch


def evaluate_loss(model, split, idx, variant: str, batch_size: int, device: str, prior: bool = False) -> float:
    """Mean L1 loss of ``model`` over entries ``idx`` of ``split`` (no gradients)."""
    return evaluate(model, split, idx, variant, batch_size, device, prior)[0]


def evaluate(model, split, idx, variant: str, batch_size: int, device: str, prior: bool = False) -> tuple[float, float]:
    """(mean L1 loss, mean IoU@0.5 against the target) of ``model`` over entries ``idx`` of ``split``
    (no gradients; entries whose IoU is undefined are left out of the mean)."""
    import torch

    model.eval()
    total, count, ious = 0.0, 0, []
    with torch.no_grad():
        for s in range(0, len(idx), batch_size):
            x, y = batch_inputs(split, idx[s:s + batch_size], variant, prior=prior)
            pred = model(torch.from_numpy(x).to(device))
            total += float(torch.abs(pred - torch.from_numpy(y).to(device)).mean()) * len(x)
            count += len(x)
            occ, ref = (pred.cpu().numpy()[:, 0] + 1) / 2, y[:, 0] > 0
            ious += [iou(o, r) for o, r in zip(occ, ref)]
    return total / max(count, 1), float(defined_mean(ious)) if ious else float("nan")


def _load_train(data_roots, cfg: ModelConfig, s: TrainSettings):
    """(split, train indices, validation indices) of the train splits of ``data_roots``, combined."""
    splits = []
    for root in data_roots:
        split = load_split(root, "train")
        if split.n != cfg.n:
            raise InputError(f"{root}: dataset is N = {split.n} but the model is N = {cfg.n}")
        if cfg.prior:
            attach_priors(split, dataset_config(root)["pad"])
        splits.append(split)
    split = concat_splits(splits)
    tr_idx, va_idx = split_validation(split.arrays["shard"], s.val_fraction)
    if s.max_train:
        tr_idx = tr_idx[: s.max_train]
    return split, tr_idx, va_idx


def _resume(path, model, opt, cfg: ModelConfig, s: TrainSettings) -> TrainState:
    blob = read_checkpoint(path)
    if blob["config"] != cfg:
        raise InputError(f"{path}: cannot resume, the checkpoint's architecture differs "
                         f"({describe_difference(blob['config'], cfg)})")
    model.load_state_dict(blob["state_dict"])
    tr = blob["train"]
    if "optimizer" in tr:
        opt.load_state_dict(tr["optimizer"])
        for group in opt.param_groups:  # the learning rate asked for now wins over the saved one
            group["lr"] = s.lr
    state = TrainState(**tr["state"])
    info(f"resuming from {path}: epoch {state.epoch}, step {state.step}, best val {state.best_val:.4f}")
    return state


INPUT_FIELDS = ("in_channels", "illumination", "prior")  # what a model may gain inputs in


def _init_weights(path, model, cfg: ModelConfig) -> None:
    """Start from the weights of checkpoint ``path`` (fresh optimiser and history).

    The architecture must be the same, except that ``cfg`` may append input channels
    (a camera map, a prior): their stem weights start at zero, so the model starts out
    computing exactly what the checkpoint did.
    """
    from dataclasses import replace

    blob = read_checkpoint(path)
    old = blob["config"]
    same_body = replace(old, **{f: getattr(cfg, f) for f in INPUT_FIELDS}) == cfg
    appended = old.in_channels == cfg.in_channels or not old.prior  # old channels stay a prefix
    if not same_body or old.in_channels > cfg.in_channels or not appended:
        raise InputError(f"{path}: cannot start from it, the checkpoint's architecture differs "
                         f"({describe_difference(old, cfg)})")
    state = dict(blob["state_dict"])
    key = "stem.0.weight"
    if old.in_channels < cfg.in_channels:
        w = model.state_dict()[key].clone().zero_()
        w[:, : old.in_channels] = state[key]
        state[key] = w
    model.load_state_dict(state)
    added = cfg.in_channels - old.in_channels
    info(f"starting from the weights of {path}" + (f" (+{added} zero-weighted input channels)" if added else ""))


def train(data_roots, out, cfg: ModelConfig, s: TrainSettings, resume: bool = False,
          init=None) -> TrainState:
    """Train on the train splits of ``data_roots`` (a dataset folder or a list of them; 10% held
    for validation); checkpoints at ``out``.

    ``resume`` continues from ``<out stem>.last.pt`` if it exists; otherwise ``init`` (a
    checkpoint path) gives the starting weights.
    """
    torch = _torch_setup(s)
    data_roots = [data_roots] if isinstance(data_roots, (str, Path)) else list(data_roots)
    dcfg = _common_config(data_roots)
    split, tr_idx, va_idx = _load_train(data_roots, cfg, s)
    model = build_model(cfg).to(s.device)
    opt = torch.optim.Adam(model.parameters(), lr=s.lr)
    state = TrainState()
    if resume and last_path(out).exists():
        state = _resume(last_path(out), model, opt, cfg, s)
    elif init is not None:
        _init_weights(init, model, cfg)
    info(f"training on {len(tr_idx)} entries, validating on {len(va_idx)} "
         f"({sum(p.numel() for p in model.parameters()):,} parameters, device {s.device})")
    data = str(data_roots[0]) if len(data_roots) == 1 else [str(r) for r in data_roots]
    meta = {"data": data, "settings": asdict(s), "pad": dcfg[0]["pad"], "root": dcfg[0].get("root", "estimated"),
            "dataset": dcfg[0] if len(dcfg) == 1 else dcfg}
    if init is not None and not state.history:  # where the fine-tune starts, on the same validation entries
        l1, v_iou = evaluate(model, split, va_idx, cfg.illumination, 2 * s.batch_size, s.device, cfg.prior)
        meta["init"] = {"checkpoint": str(init), "val_l1": l1, "val_iou": v_iou}
        info(f"before training ({Path(init).name}): val L1 {l1:.4f}, val IoU {v_iou:.3f}")
    started = time.perf_counter()
    while state.epoch < s.epochs and state.bad_epochs < s.patience:
        if s.max_steps and state.step >= s.max_steps:
            break
        t0 = time.perf_counter()
        if s.reload and state.epoch:
            split, tr_idx, va_idx = _load_train(data_roots, cfg, s)  # pick up shards written meanwhile
        train_loss = _run_epoch(model, opt, split, tr_idx, cfg, s, state)
        val, val_iou = evaluate(model, split, va_idx, cfg.illumination, 2 * s.batch_size, s.device, cfg.prior)
        _update_state(state, selection_score(s.loss, val, val_iou), train_loss, time.perf_counter() - t0,
                      s.min_rel_improvement, val_l1=val)
        state.history[-1].update(n_train=int(len(tr_idx)), n_val=int(len(va_idx)), val_iou=val_iou)
        if state.best_epoch == state.epoch:
            save_checkpoint(out, model, cfg, meta={**meta, "epoch": state.epoch, "val_l1": val,
                                                   "history": state.history})
        state.epoch += 1
        save_checkpoint(last_path(out), model, cfg, meta=meta,
                        train_state={"state": asdict(state), "optimizer": opt.state_dict()})
        h = state.history[-1]
        info(f"epoch {h['epoch']} ({h['n_train']} entries): train L1 {h['train_l1']:.4f}, val L1 {h['val_l1']:.4f} "
             f"(best {SCORE_NAMES[s.loss]} {state.best_val:.4f} at epoch {state.best_epoch}), val IoU {h['val_iou']:.3f}, "
             f"{h['seconds']:.0f} s")
        if s.max_minutes and time.perf_counter() - started >= 60 * s.max_minutes:
            info(f"stopping: the {s.max_minutes:g}-minute budget is spent (--resume continues)")
            break
    if state.bad_epochs >= s.patience:
        info(f"early stop: no {s.min_rel_improvement:.0%} improvement for {s.patience} epochs")
    return state


def _common_config(data_roots) -> list[dict]:
    """The datasets' configs; one-line error unless they share the canonical frame (N, pad, root)."""
    cfgs = [dataset_config(r) for r in data_roots]
    for r, c in zip(data_roots[1:], cfgs[1:]):
        if (c["n"], c["pad"]) != (cfgs[0]["n"], cfgs[0]["pad"]):
            raise InputError(f"{r}: N = {c['n']}, pad {c['pad']} differ from {data_roots[0]}'s "
                             f"N = {cfgs[0]['n']}, pad {cfgs[0]['pad']}; they cannot train one model")
        if c.get("root", "estimated") != cfgs[0].get("root", "estimated"):
            raise InputError(f"{r}: made with the {c.get('root', 'estimated')} root, {data_roots[0]} with the "
                             f"{cfgs[0].get('root', 'estimated')} one; they cannot train one model")
    return cfgs


def selection_score(loss: str, val_l1: float, val_iou: float) -> float:
    """What picks the best epoch and stops early (lower is better), in the objective's own terms: the
    validation L1 for ``--loss l1``, and 1 - the validation IoU for the IoU-aware ``l1+dice``."""
    return val_l1 if loss == "l1" else 1.0 - val_iou


def _update_state(state: TrainState, val: float, train_loss: float, seconds: float,
                  min_rel: float, val_l1: float | None = None) -> None:
    """Record an epoch whose selection score (:func:`selection_score`) is ``val``; early-stopping
    bookkeeping (improvement = relative drop >= min_rel)."""
    state.history.append({"epoch": state.epoch, "step": state.step, "train_l1": train_loss,
                          "val_l1": val if val_l1 is None else val_l1, "val_score": val, "seconds": seconds})
    improved = not math.isfinite(state.best_val) or val < state.best_val * (1 - min_rel)
    if val < state.best_val:
        state.best_val, state.best_epoch = val, state.epoch
    state.bad_epochs = 0 if improved else state.bad_epochs + 1


def _run_epoch(model, opt, split, tr_idx, cfg: ModelConfig, s: TrainSettings, state: TrainState) -> float:
    """One pass over ``tr_idx`` in a seeded random order; returns the mean training loss (L1, or L1 plus
    the Dice term)."""
    import torch

    rng = np.random.default_rng([s.seed, state.epoch])
    order = rng.permutation(tr_idx)
    if s.epoch_size:
        order = order[: s.epoch_size]
    batches = [np.sort(order[i:i + s.batch_size]) for i in range(0, len(order), s.batch_size)]
    if s.max_steps:
        batches = batches[: max(0, s.max_steps - state.step)]
    model.train()
    total = 0.0
    last = state.history[-1].get("val_iou") if state.history else None
    shown = f"epoch {state.epoch}" + (f" (val IoU {last:.3f})" if last is not None else "")
    for b in progress(batches, total=len(batches), description=shown):
        flip = rng.random(len(b)) < 0.5 if s.flip else None
        x, y = batch_inputs(split, b, cfg.illumination, flip, cfg.prior)
        pred = model(torch.from_numpy(x).to(s.device))
        loss = loss_of(pred, torch.from_numpy(y).to(s.device), s.loss, s.dice_weight)
        for group in opt.param_groups:
            group["lr"] = scheduled_lr(s, state.step)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        state.step += 1
        total += float(loss.detach()) * len(b)
    return total / max(sum(len(b) for b in batches), 1)


def run_train(cfg) -> TrainState:
    """``studio train``: the model and settings that ``cfg`` asks for (the command's fields), then :func:`train`."""
    if not cfg.resume:
        check_writable(cfg.out, cfg.force)
    n = load_split(cfg.data[0], "train", keys=("theta",)).n
    try:
        mcfg = ModelConfig(n=n, in_channels=(3 if cfg.illumination == "light+camera" else 2) + cfg.prior,
                           base_channels=cfg.base_channels, latent_channels=cfg.latent_channels,
                           n_down=cfg.n_down, latent_kernel=cfg.latent_kernel, separable=cfg.separable,
                           skips=cfg.skips, illumination=cfg.illumination, prior=cfg.prior)
    except ValueError as e:
        raise InputError(f"train: {e}") from None
    settings = TrainSettings(epochs=cfg.epochs, batch_size=cfg.batch_size, lr=cfg.lr, patience=cfg.patience,
                             max_train=cfg.max_train, max_steps=cfg.max_steps, max_minutes=cfg.max_minutes,
                             epoch_size=cfg.epoch_size, seed=cfg.seed, device=cfg.device, threads=cfg.threads,
                             loss=cfg.loss, dice_weight=cfg.dice_weight, schedule=cfg.schedule)
    return train(cfg.data, cfg.out, mcfg, settings, resume=cfg.resume, init=cfg.init)
