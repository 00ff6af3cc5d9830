"""Frames on a Dask cluster (``studio process --scheduler ...``), with ``dask.distributed``.

``--scheduler local`` (or ``local:N``) starts a ``LocalCluster`` here: N worker processes
(default one per CPU core), one thread each, since each frame's work is numpy, OpenCV, torch
or Cycles and uses the process's cores itself. Any other value is the address of a running
scheduler (``tcp://host:8786``); its workers must see the sequence and the output folder at
the same paths (docs/cluster.md).

The per-frame stage functions are module-level functions of a frame index and read-only
state: Dask sends them by reference, and the state (the scene, the stage's plan or settings)
once to every worker (``Client.scatter(..., broadcast=True)``). A worker keeps what it
builds for many frames (the render scene, the CNN's weights: :func:`studio.pipeline.parallel.per_process`).
Results arrive in completion order with their frame, and the stages sort them, so the
outputs do not depend on the order. Every worker first gets :func:`tune_malloc`: a Dask
nanny starts its workers with ``MALLOC_TRIM_THRESHOLD_=65536``, which fixes glibc's mmap
threshold at 128 KiB, so every temporary array of a hull is mapped and unmapped anew; measured
here, that made a frame's hull 2.4x slower in a worker (528 against 220 ms). A task's exception (e.g. an InputError naming a
corrupt mask) is raised again here, as the same one-line error; the frames still queued
are cancelled.
"""

from __future__ import annotations

import logging
import uuid
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from typing import Any

from calib.errors import InputError
from studio.console import info
from studio.pipeline.parallel import cpu_workers

CONNECT_TIMEOUT_S = 10


def _distributed():
    try:
        import distributed
    except ImportError:
        raise InputError("--scheduler: dask.distributed is not installed (pip install distributed)") from None
    return distributed


def parse_scheduler(spec: str) -> tuple[str, int]:
    """``local`` / ``local:N`` -> ("local", N, 0 for one per core); an address -> (address, 0)."""
    if spec == "local" or spec.startswith("local:"):
        n = spec.partition(":")[2] or "0"
        if not n.isdigit():
            raise InputError(f"--scheduler {spec}: local:N needs a worker count N, e.g. local:4")
        return "local", int(n)
    if not spec.strip():
        raise InputError("--scheduler: give local, local:N or a scheduler address such as tcp://host:8786")
    return spec, 0


@contextmanager
def cluster_client(spec: str | None, workers: int = 0):
    """A ``distributed.Client`` for ``spec`` (module docstring) while the block runs, or None without one.

    ``workers``: the local cluster's size when ``spec`` is plain ``local`` (0: one per core).
    """
    if spec is None:
        yield None
        return
    distributed = _distributed()
    where, n = parse_scheduler(spec)
    if where == "local":
        n = n or cpu_workers(1 << 30, workers)
        with _spawnable_path(), distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                                      silence_logs=logging.ERROR) as cluster, distributed.Client(cluster) as client:
            info(f"dask: a local cluster of {n} worker processes")
            yield _prepared(client)
        return
    try:
        client = distributed.Client(where, timeout=CONNECT_TIMEOUT_S)
    except (OSError, TimeoutError, ValueError) as e:
        raise InputError(f"--scheduler {spec}: cannot reach a Dask scheduler there ({e})") from None
    with client:
        info(f"dask: scheduler {where}, {cluster_size(client)} worker(s)")
        yield _prepared(client)


@contextmanager
def _spawnable_path():
    """sys.path without Blender's script folders while the local workers start (they inherit it):
    once bpy is imported here, its ``scripts/modules`` lead a fresh ``import bpy`` to the wrong
    package (``No module named '_bpy'``, measured)."""
    import os
    import sys

    saved = list(sys.path)
    sys.path[:] = [p for p in saved if f"{os.sep}bpy{os.sep}" not in p]
    try:
        yield
    finally:
        sys.path[:] = saved


MMAP_THRESHOLD = 32 << 20  # bytes: arrays below this come from the heap and are reused
TRIM_THRESHOLD = 128 << 20  # bytes of free heap kept before it is given back to the system


def tune_malloc() -> bool:
    """Let this process's glibc malloc reuse the heap for arrays up to :data:`MMAP_THRESHOLD`
    (module docstring); False where there is no glibc (nothing changes)."""
    import ctypes
    import ctypes.util

    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        m_trim_threshold, m_mmap_threshold = -1, -3  # glibc's malloc.h
        return bool(libc.mallopt(m_mmap_threshold, MMAP_THRESHOLD) and libc.mallopt(m_trim_threshold, TRIM_THRESHOLD))
    except (OSError, AttributeError):
        return False


def _prepared(client):
    client.run(tune_malloc)
    return client


def cluster_size(client) -> int:
    """The number of worker threads on the cluster (at least 1)."""
    return max(1, sum(client.nthreads().values()))


def map_on_cluster(client, fn: Callable, items: Iterable[int], args: tuple = ()) -> Iterator[tuple[int, Any]]:
    """Yield ``(item, fn(item, *args))`` for every item as the cluster finishes them (module docstring)."""
    distributed = _distributed()
    items = list(items)
    if not items:
        return
    shared = [client.scatter(a, broadcast=True, hash=False) for a in args]
    run = uuid.uuid4().hex[:8]
    futures = {client.submit(fn, item, *shared, key=f"{fn.__name__}-{run}-{item}", pure=False): item
               for item in items}
    try:
        for future in distributed.as_completed(futures):
            yield futures[future], future.result()  # a task's exception is raised here
    finally:
        client.cancel(list(futures) + shared)
