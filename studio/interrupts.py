"""How a run stops on Ctrl-C (SIGINT) and SIGTERM: at once, in every stage, with one line.

:func:`install` (the CLI calls it first) makes both signals raise :class:`Interrupted`, a
KeyboardInterrupt that knows its signal; the CLI prints one line and exits 128 + signal
(130 for SIGINT, 143 for SIGTERM). Outputs are written atomically (:mod:`calib.fileio`), so
an interrupt between two writes leaves every file complete. Three places need more:

- **Cycles renders** run for seconds in C++ without returning to Python, and Blender prints
  and drops a KeyboardInterrupt raised in its render callback, so the run went on. Blender
  offers Python no way to cancel a render. Inside :func:`native_call` the signals are
  :func:`held` (never raised in the main thread), and a watchdog thread, woken by the signal
  itself (``signal.set_wakeup_fd``), writes the one line, runs the :func:`on_abort` hooks
  (the run folder's marker) and ends the process with ``os._exit``. Nothing is half-written
  then: the main thread only writes outputs between renders, and the watchdog holds the
  lock the main thread needs to leave the render.
- **Imports of bpy and open3d** (1-2 s each). An interrupt inside bpy's start-up is caught
  by Blender's own script loader, which goes on half-initialised (dozens of tracebacks, then
  a segmentation fault); inside open3d's it becomes ``ImportError: initialization failed``.
  :func:`import_quietly` runs the import as a :func:`native_call`.
- **Blender work between renders**: building a scene (``read_factory_settings`` registers the
  add-ons, in Python) and setting properties (Python update callbacks) run Python inside
  Blender, which swallows a KeyboardInterrupt raised there; the run then went on to the next
  render. The render stage runs :func:`watched`: the watchdog ends the process at any point,
  removing the temporary files of atomic writes under way (``calib.fileio.IN_FLIGHT``).
- **Forked worker processes** (:mod:`studio.pipeline.parallel`): :func:`worker_signals`
  makes them ignore SIGINT (the parent gets it and ends them) and leave quietly on SIGTERM
  (what ``Pool.terminate`` sends), removing any temporary file they were writing.

Before :func:`install`, while the CLI imports its modules, :func:`exit_at_once` ends the
process with the one line (a KeyboardInterrupt there would be a traceback). Measured stops on
a tiny sequence (tests/studio/test_faults.py): carving 0.03 s, the CNN 0.3 s, a Cycles render
0.2-0.3 s, the import of open3d 0.2-0.3 s, of bpy 0.4-0.9 s.
"""

from __future__ import annotations

import importlib
import os
import signal
import sys
import threading
from collections.abc import Callable
from contextlib import contextmanager

from calib.fileio import IN_FLIGHT

SIGNALS = (signal.SIGINT, signal.SIGTERM)

_lock = threading.Lock()
_state: dict = {"armed": 0, "watchdog": None, "hooks": [], "cleanup": []}


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM, raised in the main thread. ``detail`` says where the run stopped and what it kept."""

    def __init__(self, signum: int = signal.SIGINT, detail: str = ""):
        super().__init__(signum, detail)
        self.signum, self.detail = signum, detail

    @property
    def exit_code(self) -> int:
        return 128 + self.signum


def signal_name(signum: int) -> str:
    return signal.Signals(signum).name


def exit_code(exc: BaseException) -> int:
    """128 + the signal of a KeyboardInterrupt (a plain one is SIGINT's: 130)."""
    return 128 + getattr(exc, "signum", signal.SIGINT)


def message(exc: BaseException) -> str:
    """The one line for an interrupt: ``interrupted (SIGINT): <detail>``."""
    signum = getattr(exc, "signum", signal.SIGINT)
    detail = getattr(exc, "detail", "")
    return f"interrupted ({signal_name(signum)})" + (f": {detail}" if detail else "")


def _raise(signum, frame):
    raise Interrupted(signum)


def install() -> None:
    """SIGINT and SIGTERM raise :class:`Interrupted` (a SIGINT ignored by the shell, as for a
    background job, stays ignored), and the watchdog of :func:`native_call` waits for them."""
    if threading.current_thread() is not threading.main_thread():
        return
    for signum in SIGNALS:
        if signal.getsignal(signum) in (signal.SIG_DFL, signal.default_int_handler, _raise, _exit_now):
            signal.signal(signum, _raise)
    if _state["watchdog"] is None:
        r, w = os.pipe()
        os.set_blocking(w, False)
        signal.set_wakeup_fd(w, warn_on_full_buffer=False)
        _state["watchdog"] = threading.Thread(target=_watch, args=(r,), name="studio-interrupts", daemon=True)
        _state["watchdog"].start()


def _watch(fd: int) -> None:
    """The watchdog: every signal Python handles writes its number to ``fd``; inside a
    :func:`native_call`, SIGINT or SIGTERM ends the process here and now."""
    while True:
        for signum in os.read(fd, 64):
            if signum in SIGNALS:
                with _lock:
                    if _state["armed"]:
                        _abort(signum)


def _abort(signum: int) -> None:
    """Print the one line, run the abort hooks, remove the native call's temporary files, exit."""
    exc = Interrupted(signum)
    for hook in list(_state["hooks"]):
        try:
            exc.detail = hook(exc) or exc.detail
        except Exception:  # noqa: BLE001 - best effort: the process ends either way
            pass
    for path in [*_state["cleanup"], *IN_FLIGHT]:  # the EXR of the render, atomic writes under way
        try:
            os.remove(path)
        except OSError:
            pass
    try:
        say(message(exc), newline=True)
    finally:
        os._exit(exc.exit_code)


def say(line: str, newline: bool = False) -> None:
    """Print the interrupt's one line on the shared console (plain stderr if that cannot be had,
    e.g. when the interrupt came while rich was importing); ``newline`` ends a progress bar's line first."""
    try:
        from studio.console import get_console

        console = get_console()
        console.show_cursor(True)
        console.print(("\n" if newline and console.is_terminal else "") + f"[red]{line}[/red]", soft_wrap=True)
    except Exception:  # noqa: BLE001 - the line must come out whatever state the imports are in
        sys.stderr.write(line + "\n")
    sys.stderr.flush()


def exit_at_once() -> None:
    """Until :func:`install`: SIGINT or SIGTERM print the one line and end the process now (for the
    CLI's own imports, before anything is written; a KeyboardInterrupt there is a traceback)."""
    if threading.current_thread() is not threading.main_thread():
        return
    for signum in SIGNALS:
        if signal.getsignal(signum) in (signal.SIG_DFL, signal.default_int_handler):
            signal.signal(signum, _exit_now)


def _exit_now(signum, frame):
    sys.stderr.write(message(Interrupted(signum)) + "\n")
    sys.stderr.flush()
    os._exit(128 + signum)


def on_abort(hook: Callable[[Interrupted], str | None]) -> Callable[[], None]:
    """Run ``hook(exc)`` if the watchdog ends the process (it may return the line's detail);
    returns the function that removes the hook again."""
    _state["hooks"].append(hook)
    return lambda: _state["hooks"].remove(hook) if hook in _state["hooks"] else None


@contextmanager
def native_call(*temporary_paths):
    """Run the body (a call into native code that does not return to Python for seconds, e.g. a
    Cycles render) so that SIGINT or SIGTERM end the process at once (module docstring), after
    removing ``temporary_paths``. The signals are :func:`held` meanwhile, so none is raised inside
    Blender's callbacks; without :func:`install` (no watchdog) they act when the body is done."""
    with held():
        with _lock:
            _state["armed"] += 1
            _state["cleanup"].extend(str(p) for p in temporary_paths)
        try:
            yield
        finally:
            with _lock:
                _state["armed"] -= 1
                for p in temporary_paths:
                    _state["cleanup"].remove(str(p))


@contextmanager
def watched():
    """Where the watchdog is installed, run the body as a :func:`native_call` (a signal ends the
    process at once); elsewhere just run it. For stretches of Blender work, where any property set
    or operator may run Python code inside Blender, which swallows a KeyboardInterrupt raised there."""
    if _state["watchdog"] is None:
        yield
        return
    with native_call():
        yield


@contextmanager
def held():
    """Hold SIGINT and SIGTERM while the body runs, then raise :class:`Interrupted` for the first
    that came (so it never lands inside code that would swallow it). Main thread only; elsewhere
    the body just runs."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    got: list[int] = []
    saved = {s: h for s in SIGNALS if callable(h := signal.getsignal(s))}  # not those ignored
    for s in saved:
        signal.signal(s, lambda signum, frame: got.append(signum))
    try:
        yield
    finally:
        for s, h in saved.items():
            signal.signal(s, h)
    if got:
        raise Interrupted(got[0])


def import_quietly(name: str):
    """``importlib.import_module(name)`` as a :func:`native_call`: SIGINT and SIGTERM never land
    inside it (for bpy and open3d: module docstring), and end the process at once when the
    watchdog can run (between the import's native steps). Already imported: returned at once."""
    if name in sys.modules:
        return sys.modules[name]
    with native_call():
        return importlib.import_module(name)


@contextmanager
def forking():
    """Start worker processes in the body (a ``multiprocessing`` pool). The signals are :func:`held`
    here, and blocked, so each worker is born with them blocked until :func:`worker_signals` has set
    its own handlers: a SIGTERM that came earlier ran the parent's handler inside the worker's
    start-up, where Python drops the exception, and the worker outlived the run (measured: 1 run in
    40 hung when SIGINT came while the pool started). Main thread only; elsewhere the body just runs."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    with held():
        old = signal.pthread_sigmask(signal.SIG_BLOCK, SIGNALS)
        try:
            yield
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)


def worker_signals() -> None:
    """In a forked worker process: ignore SIGINT, leave quietly on SIGTERM (module docstring), then
    take the signals that :func:`forking` blocked."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _leave)
    try:
        signal.set_wakeup_fd(-1)  # the parent's watchdog pipe is not this process's
    except ValueError:
        pass
    signal.pthread_sigmask(signal.SIG_UNBLOCK, SIGNALS)


def _leave(signum, frame):
    raise SystemExit(128 + signum)
