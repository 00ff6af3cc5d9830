"""``studio sequence check``: validate a sequence folder and print a summary table."""

from __future__ import annotations

from studio.console import table
from studio.sequence.loader import open_sequence

_SHOW_EMPTY = 5


def _empty_cell(empty: dict[int, list[str]] | None, name: str) -> str:
    if empty is None:
        return "not checked"
    frames = [f for f, cams in empty.items() if name in cams]
    shown = ", ".join(f"{f:06d}" for f in frames[:_SHOW_EMPTY])
    shown += ", ..." if len(frames) > _SHOW_EMPTY else ""
    return f"{len(frames)} ({shown})" if frames else "0"


def summary_table(seq, empty):
    """A rich Table: one row per camera (frames, size, mask and RGB storage, empty frames)."""
    rows = []
    for name in seq.names:
        w, h = seq.camera(name).image_size
        rows.append((name, str(len(seq.frames)), f"{w}x{h}", seq.mask_source(name),
                     seq.image_source(name) or "-", _empty_cell(empty, name)))
    return table(f"{seq.root} ({seq.calib_path.name})",
                 ("camera", "frames", "size", "masks", "RGB", "empty frames"), rows)


def check_sequence(seq_dir, cameras=None, select=None, quick: bool = False):
    """Open (and so validate) the sequence, print the summary table and a one-line summary on stdout;
    returns the :class:`~studio.sequence.loader.Sequence`. ``quick`` skips decoding masks for empty frames."""
    from rich.console import Console

    seq = open_sequence(seq_dir, cameras, select)
    empty = None if quick else seq.empty
    out = Console(highlight=False)
    out.print(summary_table(seq, empty))
    frames = seq.frames
    valid = "not checked" if empty is None else str(len(frames) - len(empty))
    truth = "none" if seq.truth is None else (
        f"{len(seq.truth.frames)} frames ({seq.truth.character}, {seq.truth.motion})")
    n = len(seq.names)
    out.print(f"{n} camera{'s' if n != 1 else ''}, frames {frames[0]}-{frames[-1]} ({len(frames)}), "
              f"{seq.fps:g} fps, valid frames: {valid}, truth: {truth}", soft_wrap=True)
    return seq
