"""The one shared rich console, and progress bars that write to it."""

from __future__ import annotations

import contextlib
import functools

_QUIET = [0]  # > 0 inside quiet(): info, warnings and progress bars are held back


@functools.lru_cache(maxsize=1)
def get_console():
    """The shared :class:`rich.console.Console` (stderr, so stdout stays clean for data)."""
    from rich.console import Console

    return Console(stderr=True, highlight=False)


@contextlib.contextmanager
def quiet():
    """Hold back the lines and progress bars of the work inside (e.g. the stages a sweep runs dozens
    of times under its own progress bar); errors still reach the user as exceptions."""
    _QUIET[0] += 1
    try:
        yield
    finally:
        _QUIET[0] -= 1


def info(message: str) -> None:
    """Print one informational line (e.g. "voxel size 1.2 cm, chosen from ...")."""
    if not _QUIET[0]:
        get_console().print(message)


def warn(message: str) -> None:
    """Print one warning, on one line however long (a cause said once; grouped by the caller)."""
    if not _QUIET[0]:
        get_console().print(f"[yellow]warning:[/yellow] {message}", soft_wrap=True)


def progress(iterable, total: int | None = None, description: str = "working"):
    """Iterate with a rich progress bar on the shared console (a plain iteration inside :func:`quiet`)."""
    if _QUIET[0]:
        return iter(iterable)
    from rich.progress import track

    return track(iterable, total=total, description=description, console=get_console(),
                 transient=False)


def table(title: str, columns, rows):
    """A :class:`rich.table.Table` with ``columns`` and one row per tuple of text cells in ``rows``."""
    from rich.table import Table

    t = Table(title=title)
    for col in columns:
        t.add_column(col)
    for row in rows:
        t.add_row(*row)
    return t
