"""Frames in parallel: a per-frame function mapped over the frames in forked worker processes.

The per-frame stages are plain functions of a frame index and read-only state (the scene, the
stage's plan), and most of their time is numpy, scipy and OpenCV work that holds the GIL in
small pieces, so threads do not overlap it; processes do. The workers are *forked* after the
state is set, so they inherit it (and the imported modules) instead of receiving it pickled, and
start in milliseconds. Measured here (2 cores): OpenCV keeps working in a forked child as long as
the child does not reconfigure its thread pool (``cv2.setNumThreads`` in a child hangs), so the
workers leave it alone.

Each worker takes every n-th frame and sends ``(frame, result)`` back through its own pipe; the
workers share no lock and no queue. That is what makes stopping them certain: with
``multiprocessing.Pool``, an interrupt while the pool started left, about once in 40 runs, a
worker waiting forever on the task queue's lock and the parent joining it forever. On an error
or an interrupt the parent sends SIGTERM (a worker leaves quietly, removing the temporary file it
was writing: :func:`studio.interrupts.worker_signals`), then SIGKILL to any left after
:data:`GRACE_S`. The workers ignore SIGINT: Ctrl-C reaches the parent, which stops them.
A worker's exception comes back to the parent and is raised there. Results arrive in completion
order with their frame; callers sort them, so the outputs do not depend on the order (the same
function runs on the same inputs either way).

:func:`per_process` keeps the state a process builds once for many frames (a worker's
renderer, its CNN weights), here or on a cluster worker (:mod:`studio.pipeline.pool`).
"""

from __future__ import annotations

import os
import pickle
import select
import signal
import time
from collections.abc import Callable, Hashable, Iterable, Iterator
from typing import Any

from calib.errors import InputError
from studio.interrupts import forking, worker_signals

_STATE: dict[str, Any] = {}  # what the forked workers inherit: the function and its shared arguments
GRACE_S = 0.5  # how long stopped workers get to leave on SIGTERM before SIGKILL


_PER_PROCESS: dict[Hashable, tuple[Hashable, Any]] = {}


def per_process(kind: str, key: Hashable, build: Callable[[], Any]) -> Any:
    """This process's ``kind`` of state (e.g. "renderer") for ``key``: built by ``build()`` the first
    time, then reused while the key stays the same (one key per kind is kept)."""
    held = _PER_PROCESS.get(kind)
    if held is None or held[0] != key:
        _PER_PROCESS.pop(kind, None)  # free the old one before building the new
        _PER_PROCESS[kind] = (key, build())
    return _PER_PROCESS[kind][1]


def drop_per_process(kind: str) -> None:
    """Forget this process's ``kind`` of state (e.g. the renderer once a stage is done here)."""
    _PER_PROCESS.pop(kind, None)


def cpu_workers(n_items: int, workers: int = 0) -> int:
    """How many processes to use for ``n_items`` frames: ``workers`` if given (> 0), else one per
    CPU core this process may run on, and never more than there are frames."""
    if workers < 0:
        raise InputError(f"workers: {workers} is not a count (0: one per CPU core)")
    if workers == 0:
        workers = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return max(1, min(workers, n_items))


def map_frames(fn: Callable, items: Iterable[int], args: tuple = (), workers: int = 0) -> Iterator[tuple[int, Any]]:
    """Yield ``(item, fn(item, *args))`` for every item, in completion order.

    ``workers`` processes (0: :func:`cpu_workers`); with one worker, or where fork is not
    available, everything runs here, in order. ``fn`` and ``args`` reach the workers through
    fork, so they need not be picklable; the results must be.
    """
    items = list(items)
    n = cpu_workers(len(items), workers)
    if n == 1 or not hasattr(os, "fork"):
        for item in items:
            yield item, fn(item, *args)
        return
    _STATE.update(fn=fn, args=args)
    procs: dict[int, int] = {}  # pid -> the read end of its pipe
    try:
        with forking():  # an interrupt acts once the workers exist, never inside a worker's start-up
            for k in range(n):
                pid, fd = _start(items[k::n])
                procs[pid] = fd
        yield from _results(procs, len(items))
    except BaseException:
        _stop(procs)  # an error or Ctrl-C: stop the other frames now
        raise
    finally:
        _reap(procs)
        _STATE.clear()


def _start(chunk: list[int]) -> tuple[int, int]:
    """Fork a worker for ``chunk``; (its pid, the parent's end of its pipe)."""
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.close(r)
        _work(chunk, w)  # never returns
    os.close(w)
    return pid, r


def _work(chunk: list[int], fd: int) -> None:
    """The worker: each item's ``(item, (ok, result or exception))`` down the pipe, then exit."""
    code = 0
    try:
        worker_signals()
        for item in chunk:
            try:
                got = (True, _STATE["fn"](item, *_STATE["args"]))
            except Exception as e:  # noqa: BLE001 - it is raised again in the parent
                got = (False, e)
            try:
                data = pickle.dumps((item, got))
            except Exception as e:  # noqa: BLE001 - an unpicklable result or exception
                data = pickle.dumps((item, (False, RuntimeError(f"frame {item}: {e!r}"))))
            _send(fd, len(data).to_bytes(8, "little") + data)
    except SystemExit as e:
        code = e.code if isinstance(e.code, int) else 1
    except BaseException:  # noqa: BLE001 - a worker never unwinds into the parent's code
        code = 1
    os._exit(code)


def _send(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]


def _results(procs: dict[int, int], n_items: int) -> Iterator[tuple[int, Any]]:
    """``(item, result)`` as the workers send them (8-byte length, then the pickle); a worker's
    exception is raised here."""
    buffers = {fd: bytearray() for fd in procs.values()}
    got = 0
    while buffers:
        ready, _, _ = select.select(list(buffers), [], [])
        for fd in ready:
            chunk = os.read(fd, 1 << 20)
            if not chunk:  # the worker is done (or gone)
                del buffers[fd]
                continue
            buf = buffers[fd]
            buf += chunk
            while len(buf) >= 8 and len(buf) >= 8 + (size := int.from_bytes(buf[:8], "little")):
                item, (ok, value) = pickle.loads(bytes(buf[8:8 + size]))
                del buf[:8 + size]
                if not ok:
                    raise value
                got += 1
                yield item, value
    if got != n_items:
        raise RuntimeError(f"a worker process ended early ({got} of {n_items} frames came back)")


def _stop(procs: dict[int, int]) -> None:
    """SIGTERM every worker still running; SIGKILL those still there after :data:`GRACE_S`."""
    alive = set(_signal(procs, signal.SIGTERM))
    deadline = time.monotonic() + GRACE_S
    while alive and time.monotonic() < deadline:
        alive = {pid for pid in alive if os.waitpid(pid, os.WNOHANG) == (0, 0)}
        time.sleep(0.005)
    for pid in alive:
        _signal({pid: None}, signal.SIGKILL)


def _signal(procs, signum: int) -> list[int]:
    sent = []
    for pid in procs:
        try:
            os.kill(pid, signum)
            sent.append(pid)
        except ProcessLookupError:
            pass
    return sent


def _reap(procs: dict[int, int]) -> None:
    """Close the pipes and wait for every worker (after a normal end they have exited)."""
    for pid, fd in procs.items():
        os.close(fd)
        try:
            os.waitpid(pid, 0)
        except ChildProcessError:
            pass
