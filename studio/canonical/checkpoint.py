"""Checkpoints: model weights together with the config that built them.

A checkpoint is a ``torch.save`` dict::

    {"format": "studio-shadow-cnn", "format_version": 1, "model": ModelConfig dict,
     "state_dict": ..., "train": {...training state, optional...}, "meta": {...}}

Loading checks the format and rebuilds the model from the stored config; asking for a
particular architecture that differs gives a one-line :class:`InputError`.
"""

from __future__ import annotations

from pathlib import Path

from calib.errors import InputError
from calib.fileio import atomic_path
from studio.canonical.model import ModelConfig, build_model

FORMAT = "studio-shadow-cnn"
FORMAT_VERSION = 1


def save_weights(path, model, blob: dict) -> Path:
    """Write ``blob`` plus ``model``'s weights (``state_dict``, on the CPU) to ``path`` atomically, with
    ``torch.save``; the one writer of the shipped weight files' format."""
    import torch

    blob = {**blob, "state_dict": {k: v.detach().cpu() for k, v in model.state_dict().items()}}
    with atomic_path(path, force=True) as tmp:
        torch.save(blob, tmp)
    return Path(path)


def load_weights(path, fmt: str, what: str, kind: str, missing: str) -> dict:
    """The ``torch.save`` dict at ``path``, checked to be one of format ``fmt``; one-line InputErrors that
    name the file: "<missing>", "not a readable <what> (...)", "not a <kind>"."""
    import torch

    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: {missing}")
    try:
        blob = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as e:  # torch raises many kinds for a corrupt file
        raise InputError(f"{path}: not a readable {what} ({type(e).__name__})") from None
    if not isinstance(blob, dict) or blob.get("format") != fmt:
        raise InputError(f"{path}: not a {kind}")
    return blob


def save_checkpoint(path, model, cfg: ModelConfig, train_state: dict | None = None,
                    meta: dict | None = None) -> Path:
    """Write ``model``'s weights and ``cfg`` (plus optional training state) to ``path`` atomically."""
    return save_weights(path, model, {"format": FORMAT, "format_version": FORMAT_VERSION, "model": cfg.to_dict(),
                                      "train": train_state or {}, "meta": meta or {}})


def read_checkpoint(path) -> dict:
    """The raw checkpoint dict, validated (format, config); errors name the file."""
    path = Path(path)
    blob = load_weights(path, FORMAT, "checkpoint", "studio shadow-CNN checkpoint", "checkpoint not found")
    version = blob.get("format_version", 0)
    if isinstance(version, bool) or not isinstance(version, int):
        raise InputError(f"{path}: checkpoint format_version must be an integer, got {str(version)[:40]!r}")
    if version > FORMAT_VERSION:
        raise InputError(f"{path}: checkpoint format {version} is newer than this "
                         f"studio supports ({FORMAT_VERSION})")
    if not isinstance(blob.get("model"), dict) or not isinstance(blob.get("state_dict"), dict):
        raise InputError(f"{path}: checkpoint lacks its model config or weights ('model', 'state_dict')")
    try:
        blob["config"] = ModelConfig.from_dict(blob["model"])
    except (TypeError, ValueError) as e:
        raise InputError(f"{path}: bad model config in checkpoint ({str(e)[:200]})") from None
    return blob


def describe_difference(a: ModelConfig, b: ModelConfig) -> str:
    """'n 128 vs 256, latent_kernel 7 vs 15' for the fields where two configs differ."""
    da, db = a.to_dict(), b.to_dict()
    return ", ".join(f"{k} {da[k]} vs {db[k]}" for k in da if da[k] != db[k])


def load_model(path, expect: ModelConfig | None = None, device: str = "cpu"):
    """(model in eval mode, ModelConfig, checkpoint dict) from ``path``.

    With ``expect``, a checkpoint of another architecture is refused with a one-line
    error that lists the differing fields.
    """
    blob = read_checkpoint(path)
    cfg: ModelConfig = blob["config"]
    if expect is not None and expect != cfg:
        raise InputError(f"{path}: checkpoint architecture differs from the requested one "
                         f"({describe_difference(cfg, expect)})")
    model = build_model(cfg)
    try:
        model.load_state_dict(blob["state_dict"])
    except (RuntimeError, TypeError, ValueError, AttributeError):  # missing, extra or misshapen tensors
        raise InputError(f"{path}: weights do not match the stored config "
                         f"(version {cfg.version}); the checkpoint is damaged or from another build") from None
    return model.to(device).eval(), cfg, blob
