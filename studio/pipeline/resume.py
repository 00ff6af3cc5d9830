"""Resuming a run: each frame's result of a stage is kept with a digest of its inputs, and reused.

A per-frame stage (the hull, the CNN, the renders) computes, for every frame, a :class:`Digest`
of everything its result depends on: the masks it reads (their decoded pixels, whatever the
source), the cameras and lights (internal world), the options that change the result, and
the *code version* of the stage, the SHA-256 of the source files it runs (:func:`code_digest`;
an edit to ``recon/`` redoes every hull, an edit to the renderer every render). It then asks
its :class:`FrameCache`: a frame whose digest matches the record of an earlier run is not
computed again; its result comes back from the record exactly as it was computed, so the
sequence-level outputs built from it (scores, temporal smoothing, videos, the report) are the
same as in a run that computed it.

A record is ``OUT/cache/<stage>/000000.pkl``, written atomically *after* the frame's output
files, so an interrupted run leaves only complete records: the next run redoes the frames
without one. It is a pickle of ``(digest, files, payload)``, ``payload`` the pickled result;
the payload is unpickled only when the digest matches (the same code wrote it). ``files`` are
the frame's output files (relative to ``OUT``): a frame that is no longer part of the run, or
whose outputs change name (another light), has its earlier files removed (:meth:`FrameCache.prune`).
The records are the tool's own files, written by this code into the output folder: like any
pickle, they are not for files of unknown origin.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.util
import os
import pickle
from functools import lru_cache
from pathlib import Path

import numpy as np

from calib.fileio import atomic_path

CACHE = "cache"  # the records' folder in OUT

# what each stage runs: packages and modules whose source is its code version (code_digest)
STAGE_CODE = {
    "recon": ("calib", "recon", "studio.pipeline.hull_stage"),
    "cnn": ("calib", "studio.canonical", "studio.pipeline.cnn_stage"),
    "render": ("calib", "recon.mesh", "studio.render", "studio.pipeline.render_stage", "reports.metrics",
               "temporal.flicker"),
    "report": ("reports", "studio.pipeline.report_stage", "studio.pipeline.scores", "temporal",
               "studio.pipeline.temporal_stage"),
}


@lru_cache(maxsize=None)
def code_digest(*modules: str) -> str:
    """SHA-256 (hex) of the source of these packages (every ``.py`` below them) and modules."""
    h = hashlib.sha256()
    for name in modules:
        spec = importlib.util.find_spec(name)
        if spec is None or spec.origin is None:
            raise ValueError(f"code_digest: no module {name!r}")
        origin = Path(spec.origin)
        files = sorted(origin.parent.rglob("*.py")) if origin.name == "__init__.py" else [origin]
        for path in files:
            h.update(str(path.relative_to(origin.parent)).encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


@lru_cache(maxsize=None)
def file_digest(path: str, size: int, mtime_ns: int) -> str:
    """SHA-256 (hex) of a file's bytes (cached per size and modification time)."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def digest_of_file(path) -> str:
    st = os.stat(path)
    return file_digest(str(Path(path).resolve()), st.st_size, st.st_mtime_ns)


def folder_digest(root, skip=()) -> str:
    """SHA-256 (hex) of every file below ``root`` (relative names and contents), leaving out the
    folders in ``skip`` (e.g. an output folder inside it)."""
    root, h = Path(root), hashlib.sha256()
    skip = [Path(s).resolve() for s in skip]
    for path in sorted(root.rglob("*")):
        if not path.is_file() or any(path.resolve().is_relative_to(s) for s in skip):
            continue
        h.update(str(path.relative_to(root)).encode() + b"\0" + digest_of_file(path).encode())
    return h.hexdigest()


class Digest:
    """An incremental SHA-256 of values: ``Digest().add(stage_code, cameras, masks).hex()``.

    Takes None, bool, int, float, str, bytes, numpy arrays (dtype, shape and bytes), lists,
    tuples and dicts of these (dicts by sorted key), and dataclasses (by their fields, e.g.
    :class:`calib.camera.Camera`). Anything else is refused (TypeError): a value that only
    hashes by identity would make every run look new.
    """

    def __init__(self):
        self._h = hashlib.sha256()

    def add(self, *values) -> "Digest":
        for v in values:
            self._feed(v)
        return self

    def hex(self) -> str:
        return self._h.hexdigest()

    def _feed(self, v) -> None:
        h = self._h
        if v is None or isinstance(v, (bool, int, float, str)):
            h.update(f"{type(v).__name__}:{v!r};".encode())
        elif isinstance(v, bytes):
            h.update(b"bytes:%d;" % len(v) + v)
        elif isinstance(v, np.ndarray) or isinstance(v, np.generic):
            a = np.ascontiguousarray(v)
            h.update(f"array:{a.dtype.str}:{a.shape};".encode() + a.tobytes())
        elif isinstance(v, (list, tuple)):
            h.update(f"{type(v).__name__}:{len(v)}[".encode())
            for x in v:
                self._feed(x)
            h.update(b"]")
        elif isinstance(v, dict):
            h.update(f"dict:{len(v)}{{".encode())
            for k in sorted(v, key=str):
                self._feed(str(k))
                self._feed(v[k])
            h.update(b"}")
        elif isinstance(v, Path):
            self._feed(str(v))
        elif dataclasses.is_dataclass(v) and not isinstance(v, type):
            h.update(f"{type(v).__name__}(".encode())
            for fld in dataclasses.fields(v):
                self._feed(fld.name)
                self._feed(getattr(v, fld.name))
            h.update(b")")
        else:
            raise TypeError(f"Digest: cannot digest a {type(v).__name__}")


class FrameCache:
    """The records of one stage's frames in ``OUT/cache/<stage>/`` (module docstring).

    ``reuse=False`` (``--force``, or no earlier output): nothing is read, every record is
    written anew. ``out=None``: no records at all (a stage run without an output folder).
    Attributes ``reused`` and ``computed`` count the frames of this run.
    """

    def __init__(self, out: Path | None, stage: str, reuse: bool = True):
        self.out, self.stage, self.reuse = out, stage, reuse and out is not None
        self.folder = None if out is None else Path(out) / CACHE / stage
        self.reused = self.computed = 0
        self._old_files: dict[int, list[str]] = {}

    def _path(self, f: int) -> Path:
        return self.folder / f"{f:06d}.pkl"

    def get(self, f: int, digest: str):
        """Frame ``f``'s earlier result if its record's digest is ``digest``, else None."""
        if not self.reuse or not self._path(f).is_file():
            return None
        try:
            old, files, payload = pickle.loads(self._path(f).read_bytes())
            self._old_files[f] = list(files)
            if old != digest or not all((self.out / p).is_file() for p in files):
                return None
            result = pickle.loads(payload)
        except Exception:  # noqa: BLE001 - an unreadable or foreign record is redone, never trusted
            return None
        self.reused += 1
        return result

    def put(self, f: int, digest: str, result, files) -> None:
        """Record frame ``f``'s ``result`` (picklable) and its output ``files`` (paths in OUT, or
        relative to it), after those files are written; files of its earlier record not among them
        are removed."""
        if self.folder is None:
            return
        files = [self._relative(p) for p in files]
        self.computed += 1
        data = pickle.dumps((digest, list(files), pickle.dumps(result, protocol=pickle.HIGHEST_PROTOCOL)),
                            protocol=pickle.HIGHEST_PROTOCOL)
        self.folder.mkdir(parents=True, exist_ok=True)
        with atomic_path(self._path(f)) as tmp:
            tmp.write_bytes(data)
        for p in set(self._old_files.pop(f, [])) - set(files):
            (self.out / p).unlink(missing_ok=True)

    def _relative(self, path) -> str:
        try:
            return str(Path(path).relative_to(self.out))
        except ValueError:  # already relative to OUT
            return str(path)

    def prune(self, frames) -> int:
        """Remove the records, and their files, of frames not in ``frames``; returns how many."""
        if self.folder is None or not self.folder.is_dir():
            return 0
        keep, n = set(frames), 0
        for path in self.folder.glob("*.pkl"):
            try:
                f = int(path.stem)
            except ValueError:
                continue
            if f in keep:
                continue
            try:
                _, files, _ = pickle.loads(path.read_bytes())
            except Exception:  # noqa: BLE001
                files = []
            for p in files:
                (self.out / p).unlink(missing_ok=True)
            path.unlink(missing_ok=True)
            n += 1
        return n
