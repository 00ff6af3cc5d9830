"""Frames in parallel: a per-frame function mapped over the frames in forked worker processes.

The per-frame stages are plain functions of a frame index and read-only state (the scene, the
stage's plan), and most of their time is numpy, scipy and OpenCV work that holds the GIL in
small pieces, so threads do not overlap it; processes do. The workers are *forked* after the
state is set, so they inherit it (and the imported modules) instead of receiving it pickled, and
start in milliseconds. They are forked before any progress bar starts its thread. Measured here
(2 cores): OpenCV keeps working in a forked child as long as the child does not reconfigure its
thread pool (``cv2.setNumThreads`` in a child hangs), so the workers leave it alone.

The workers ignore SIGINT: Ctrl-C reaches the parent, which terminates them, so an interrupt
stops the whole run at once; SIGTERM (the parent's terminate, or a kill of the whole group) makes a
worker leave quietly, removing the temporary file it was writing (:func:`studio.interrupts.worker_signals`).
A worker's exception comes back to the parent and is raised there.
Results arrive in completion order with their frame; callers sort them, so the outputs do not
depend on the order (the same function runs on the same inputs either way).
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from calib.errors import InputError
from studio.interrupts import worker_signals

_STATE: dict[str, Any] = {}  # what the forked workers inherit: the function and its shared arguments


def cpu_workers(n_items: int, workers: int = 0) -> int:
    """How many processes to use for ``n_items`` frames: ``workers`` if given (> 0), else one per
    CPU core this process may run on, and never more than there are frames."""
    if workers < 0:
        raise InputError(f"workers: {workers} is not a count (0: one per CPU core)")
    if workers == 0:
        workers = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return max(1, min(workers, n_items))


def _call(item):
    return item, _STATE["fn"](item, *_STATE["args"])


def map_frames(fn: Callable, items: Iterable[int], args: tuple = (), workers: int = 0) -> Iterator[tuple[int, Any]]:
    """Yield ``(item, fn(item, *args))`` for every item, in completion order.

    ``workers`` processes (0: :func:`cpu_workers`); with one worker, or where fork is not
    available, everything runs here, in order. ``fn`` and ``args`` reach the workers through
    fork, so they need not be picklable; the results must be.
    """
    items = list(items)
    n = cpu_workers(len(items), workers)
    if n == 1 or "fork" not in multiprocessing.get_all_start_methods():
        for item in items:
            yield item, fn(item, *args)
        return
    _STATE.update(fn=fn, args=args)
    pool = multiprocessing.get_context("fork").Pool(n, initializer=worker_signals)
    try:
        yield from pool.imap_unordered(_call, items)
        pool.close()
    except BaseException:
        pool.terminate()  # an error or Ctrl-C: stop the other frames now
        raise
    finally:
        pool.join()
        _STATE.clear()
