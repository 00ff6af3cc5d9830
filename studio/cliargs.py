"""Dataclass configs for CLI commands, turned into argparse parsers.

Each field is declared with :func:`arg`; its type annotation decides the parser type
(``bool`` fields become ``--flag`` / ``--no-flag``; ``list[...]`` fields take several values;
``Literal[...]`` fields become choices).
"""

from __future__ import annotations

import argparse
import dataclasses
import re
import types
import typing
from dataclasses import MISSING, dataclass, field
from pathlib import Path
from typing import Any, Callable

from calib.errors import InputError


def arg(help: str, default: Any = MISSING, *, positional: bool = False, short: str | None = None,
        default_factory: Any = MISSING, check: Callable[[Any], Any] | None = None):
    """A config field with its help text; ``positional`` fields have no ``--`` prefix.

    ``check(value)`` runs when the arguments are parsed (:func:`config_from_namespace`), before
    any work, on a value that is not None; it raises a one-line InputError naming the option.
    """
    meta = {"help": help, "positional": positional, "short": short, "check": check}
    if default_factory is not MISSING:
        return field(default_factory=default_factory, metadata=meta)
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class Command:
    """One CLI command: its words (e.g. ``("calib", "import", "colmap")``), config and runner."""

    path: tuple[str, ...]
    config: type
    run: Callable[[Any], Any]
    help: str = ""


def _base_type(tp):
    origin = typing.get_origin(tp)
    if origin is typing.Union or origin is types.UnionType:  # Optional[X] and X | None
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        return _base_type(args[0])
    return tp


def add_config_arguments(parser: argparse.ArgumentParser, config_cls: type) -> None:
    """Add one argument per dataclass field of ``config_cls`` to ``parser``."""
    hints = typing.get_type_hints(config_cls)
    for f in dataclasses.fields(config_cls):
        tp = _base_type(hints[f.name])
        meta = f.metadata
        has_default = f.default is not MISSING or f.default_factory is not MISSING
        default = f.default if f.default is not MISSING else (
            f.default_factory() if f.default_factory is not MISSING else None)
        help_ = meta.get("help", "")
        if has_default and default is not None and tp is not bool:
            help_ += f" (default: {default})"
        flag = f.name.replace("_", "-")
        kwargs: dict[str, Any] = {"help": help_}
        origin = typing.get_origin(tp)
        if tp is bool:
            kwargs.update(action=argparse.BooleanOptionalAction, default=default)
        elif origin is list:
            kwargs.update(nargs="+", type=_base_type(typing.get_args(tp)[0]), default=default)
        elif origin is typing.Literal:
            kwargs.update(choices=list(typing.get_args(tp)), default=default)
        else:
            kwargs.update(type=Path if tp is Path else tp, default=default)
        if meta.get("positional"):
            if has_default:
                kwargs["nargs"] = "?"
            parser.add_argument(f.name, **kwargs)
        else:
            names = [f"--{flag}"] + ([f"-{meta['short']}"] if meta.get("short") else [])
            parser.add_argument(*names, dest=f.name, required=not has_default and tp is not bool, **kwargs)


def config_from_namespace(config_cls: type, ns: argparse.Namespace):
    """The config dataclass filled from parsed arguments, each checked by its field's ``check``."""
    values = vars(ns)
    for f in dataclasses.fields(config_cls):
        check = f.metadata.get("check")
        if check is not None and values.get(f.name) is not None:
            check(values[f.name])
    names = {f.name for f in dataclasses.fields(config_cls)}
    return config_cls(**{k: v for k, v in values.items() if k in names})


def voxel_resolution(value: int) -> None:
    """``--resolution``: 0 (derive the voxel from the outputs) or an R^3-equivalent grid of at least
    ``recon.grid.MIN_RESOLUTION``."""
    from recon.grid import MIN_RESOLUTION

    if value != 0 and value < MIN_RESOLUTION:
        raise InputError(f"--resolution: must be 0 (derive the voxel from the outputs) or at least "
                         f"{MIN_RESOLUTION}, got {value}")


def parse_size(text: str) -> tuple[int, int]:
    """'640x480' -> (640, 480): an image size WxH given on the command line; one-line InputError otherwise."""
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not m:
        raise InputError(f"--size: expected WxH such as 640x480, got {text!r}")
    return int(m.group(1)), int(m.group(2))
