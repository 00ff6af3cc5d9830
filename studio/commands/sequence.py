"""``studio sequence check``: validate a sequence folder and print a summary table."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from studio.cliargs import Command, arg

_SHOW_EMPTY = 5


@dataclass
class CheckConfig:
    seq_dir: Path = arg("sequence folder (see docs/sequence_format.md)", positional=True)
    cameras: Path | None = arg("calib.json (default: SEQ_DIR/calib.json)", default=None)
    select: list[str] | None = arg("use only these cameras", default=None)
    quick: bool = arg("check the layout and headers only; don't decode masks for empty frames",
                      default=False)


def _empty_cell(empty: dict[int, list[str]] | None, name: str) -> str:
    if empty is None:
        return "not checked"
    frames = [f for f, cams in empty.items() if name in cams]
    shown = ", ".join(f"{f:06d}" for f in frames[:_SHOW_EMPTY])
    shown += ", ..." if len(frames) > _SHOW_EMPTY else ""
    return f"{len(frames)} ({shown})" if frames else "0"


def summary_table(seq, empty):
    """A rich Table: one row per camera (frames, size, mask and RGB storage, empty frames)."""
    from rich.table import Table

    table = Table(title=f"{seq.root} ({seq.calib_path.name})")
    for col in ("camera", "frames", "size", "masks", "RGB", "empty frames"):
        table.add_column(col)
    for name in seq.names:
        w, h = seq.camera(name).image_size
        table.add_row(name, str(len(seq.frames)), f"{w}x{h}", seq.mask_source(name),
                      seq.image_source(name) or "-", _empty_cell(empty, name))
    return table


def run_check(config: CheckConfig) -> None:
    from rich.console import Console

    from studio.sequence import open_sequence

    seq = open_sequence(config.seq_dir, config.cameras, config.select)
    empty = None if config.quick else seq.empty
    out = Console(highlight=False)
    out.print(summary_table(seq, empty))
    frames = seq.frames
    valid = "not checked" if empty is None else str(len(frames) - len(empty))
    truth = "none" if seq.truth is None else (
        f"{len(seq.truth.frames)} frames ({seq.truth.character}, {seq.truth.motion})")
    n = len(seq.names)
    out.print(f"{n} camera{'s' if n != 1 else ''}, frames {frames[0]}-{frames[-1]} ({len(frames)}), "
              f"{seq.fps:g} fps, valid frames: {valid}, truth: {truth}", soft_wrap=True)


COMMANDS = [Command(("sequence", "check"), CheckConfig, run_check,
                    help="validate a sequence folder and print a summary table")]
