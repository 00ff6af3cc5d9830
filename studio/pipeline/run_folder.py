"""The output folder of one run: checked before any work, then either complete or marked incomplete.

- :class:`RunFolder` checks, before any work, that the folder can be created and written
  (:func:`calib.fileio.check_output_dir`): one line naming it, nothing written.
- The stages write into the *work folder*: ``OUT`` itself when it does not exist yet; with
  ``--force`` over an earlier output, a fresh sibling ``OUT.incomplete`` that replaces ``OUT``
  only when the run succeeds. So ``OUT`` always holds the files of one run, and ``scores.json``
  describes exactly the files beside it (an earlier run's per-frame files never stay beside
  a later run's), and a run that fails or is interrupted leaves the earlier output as it was.
- While the run is under way the work folder holds :data:`MARKER`; it is removed last, so a
  folder without it is complete. It says (JSON) the command, the stages done, and, if the run
  stopped, why: ``{"status": "running" | "failed" | "interrupted", "stages_done": [...],
  "stopped": {"why": ..., "when": "after the recon stage"}}``. Every other file in the folder is complete
  (all writes are atomic). A later run refuses a folder with the marker unless ``--force``.
- ``resumable=True`` (``studio process``): a folder that holds an earlier run of the same
  command, complete or stopped, is *updated in place* instead of refused: the stages reuse
  the per-frame results whose inputs did not change (:mod:`studio.pipeline.resume`) and
  rebuild the rest. ``--force`` still starts afresh (staging folder, nothing reused). A
  folder that another process is writing now (its marker names a live pid) is refused.
  Any other existing folder is refused without ``--force``, as before.
- A file-system error (read-only, disk full, ...) becomes one line naming the path and what
  was kept (:class:`calib.errors.OutputError`); an interrupt keeps its signal and gains that
  line's detail (:class:`studio.interrupts.Interrupted`).
"""

from __future__ import annotations

import os
import shutil
import signal
import sys
import time
from pathlib import Path

from calib.errors import InputError, OutputError
from calib.fileio import check_output_dir, os_error_reason, read_json, replace_folder, write_json_atomic
from studio import interrupts

MARKER = "INCOMPLETE.json"
STAGING_SUFFIX = ".incomplete"


def unfinished(path: Path) -> dict | None:
    """The marker of an unfinished run in folder ``path``, or None (no marker, or unreadable)."""
    try:
        data = read_json(Path(path) / MARKER)
    except InputError:
        return None if not (Path(path) / MARKER).exists() else {"status": "unknown"}
    return data if isinstance(data, dict) else {"status": "unknown"}


def _check_not_unfinished(out: Path, force: bool) -> None:
    marker = unfinished(out) if out.is_dir() else None
    if marker is not None and not force:
        stopped = marker.get("stopped") or {}
        why = f": {marker.get('status')}" + (f" {stopped['when']}" if stopped.get("when") else "")
        raise InputError(f"{out}: holds an unfinished run ({MARKER}{why}); use --force to start it again")


def _is_earlier_run(out: Path, signature: str) -> bool:
    """Whether folder ``out`` holds an earlier run (complete or stopped) written with ``signature``."""
    for name in (RUN_FILE, MARKER):
        try:
            data = read_json(out / name)
        except InputError:
            continue
        if isinstance(data, dict) and data.get("signature") == signature:
            return True
    return False


def _check_not_running(out: Path) -> None:
    marker = unfinished(out) or {}
    pid = marker.get("pid")
    if marker.get("status") == "running" and isinstance(pid, int) and pid != os.getpid():
        try:
            os.kill(pid, 0)
        except (ProcessLookupError, PermissionError, OverflowError):
            return
        raise InputError(f"{out}: process {pid} is writing this run now ({MARKER}); wait for it, or stop it")


RUN_FILE = "run.json"  # a complete resumable run's signature (what a later run may update in place)


class RunFolder:
    """``with RunFolder(out, force) as work:`` write the run's files into ``work`` (module docstring).

    Construct it before any work (the checks); enter it when the inputs are validated.
    ``resumable``: a signature (e.g. "studio process") with which an earlier run's folder is
    updated in place; then :attr:`reuse` is True and the stages may reuse its per-frame records.
    """

    def __init__(self, out, force: bool = False, resumable: str | None = None):
        self.out = Path(out)
        self.signature = resumable
        self.reuse = bool(resumable) and not force and self.out.is_dir() and _is_earlier_run(self.out, resumable)
        self.resumed_from = None
        if self.reuse:
            _check_not_running(self.out)
            self.resumed_from = unfinished(self.out)
            check_output_dir(self.out, True)
            self.work = self.out
        else:
            _check_not_unfinished(self.out, force)
            check_output_dir(self.out, force)
            self.work = self.out.with_name(self.out.name + STAGING_SUFFIX) if self.out.exists() else self.out
        self.status = {"status": "running", "command": list(sys.argv), "pid": os.getpid(),
                       "started": time.strftime("%Y-%m-%dT%H:%M:%S"), "output": str(self.out),
                       "signature": resumable, "stages_done": [], "stopped": None}
        self._remove_hook = None
        self.digest: str | None = None  # the run's inputs digest, recorded in run.json at the end

    # ----- the run -------------------------------------------------------------------------
    def __enter__(self) -> Path:
        try:
            self._clear_staging()
            self.work.mkdir(parents=True, exist_ok=True)
            self._write_marker()
        except OSError as e:
            raise OutputError(f"{self.out}: cannot be written ({os_error_reason(e)} at {e.filename}); "
                              f"nothing was written") from None
        self._remove_hook = interrupts.on_abort(self._stopped)  # the watchdog's exit
        return self.work

    def done(self, stage: str) -> None:
        """Record that ``stage`` finished (in the marker: what a resume could skip)."""
        self.status["stages_done"].append(stage)
        self._write_marker()

    def __exit__(self, kind, exc, tb) -> bool:
        self._remove_hook()
        if exc is None:
            self._finish()
            return False
        if isinstance(exc, KeyboardInterrupt):
            raise interrupts.Interrupted(getattr(exc, "signum", signal.SIGINT), self._stopped(exc)) from None
        if isinstance(exc, OSError):
            where = exc.filename if exc.filename is not None else self.work
            raise OutputError(f"{where}: {os_error_reason(exc)}; {self._stopped(exc)}") from None
        self._stopped(exc)
        return False

    # ----- helpers -------------------------------------------------------------------------
    def _stage_now(self) -> str:
        done = self.status["stages_done"]
        return f"after the {done[-1]} stage" if done else "before any stage finished"

    def _stopped(self, exc: BaseException) -> str:
        """Mark the run stopped by ``exc`` (best effort: the disk may be full); say what was kept."""
        interrupted = isinstance(exc, KeyboardInterrupt)
        signum = getattr(exc, "signum", signal.SIGINT)
        why = interrupts.signal_name(signum) if interrupted else f"{type(exc).__name__}: {exc}"
        self.status.update(status="interrupted" if interrupted else "failed",
                           stopped={"why": why, "when": self._stage_now()})
        try:
            self._write_marker()
        except OSError:
            pass
        return self.kept()

    def kept(self) -> str:
        """What a stopped run leaves: "stopped <when>; the N files in WORK are complete, MARKER marks ..."."""
        n = sum(len(files) for _, _, files in os.walk(self.work)) - 1
        text = (f"stopped {self._stage_now()}; the {max(n, 0)} file(s) in {self.work} are complete and "
                f"{MARKER} there marks the run unfinished")
        if self.work != self.out:
            text += f"; the earlier output in {self.out} is unchanged"
        elif self.signature:
            text += "; run the same command again to continue it (frames already done are reused)"
        return text

    def _write_marker(self) -> None:
        write_json_atomic(self.work / MARKER, self.status, force=True)

    def _clear_staging(self) -> None:
        """Remove an earlier run's staging folder (only one that holds the marker: ours); when
        updating ``out`` in place, that of an interrupted ``--force`` run, which this run abandons."""
        staging = self.out.with_name(self.out.name + STAGING_SUFFIX)
        if self.work == self.out:
            if staging.is_dir() and (staging / MARKER).is_file():
                shutil.rmtree(staging)
            return
        if not self.work.exists():
            return
        if not (self.work / MARKER).is_file():
            raise OutputError(f"{self.work}: is in the way of the run's work folder and is not one "
                              f"(no {MARKER}); remove it")
        shutil.rmtree(self.work)

    def unchanged(self, digest: str) -> dict | None:
        """The earlier complete run's run.json if it was made from inputs with this ``digest`` and
        every file it listed is still there (then there is nothing to redo); else None."""
        if not self.reuse or self.resumed_from is not None:
            return None
        try:
            run = read_json(self.out / RUN_FILE)
        except InputError:
            return None
        if not isinstance(run, dict) or run.get("digest") != digest or not isinstance(run.get("files"), list):
            return None
        return run if all((self.out / f).is_file() for f in run["files"]) else None

    def _finish(self) -> None:
        """Record the run (run.json: its signature, inputs digest and files), remove the marker; with a
        staging folder, swap it in for the earlier output."""
        if self.signature:
            files = sorted(str(p.relative_to(self.work)) for p in self.work.rglob("*")
                           if p.is_file() and p.name not in (MARKER, RUN_FILE))
            write_json_atomic(self.work / RUN_FILE, {"signature": self.signature, "command": self.status["command"],
                                                     "finished": time.strftime("%Y-%m-%dT%H:%M:%S"),
                                                     "digest": self.digest, "files": files}, force=True)
        (self.work / MARKER).unlink()
        if self.work != self.out:
            replace_folder(self.work, self.out)
