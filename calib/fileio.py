"""Low-level file helpers shared by every package: atomic writes and the --force guard.

Lives in ``calib`` because it is the lowest layer; nothing here knows about cameras.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

from calib.errors import InputError, OutputError


def check_writable(path, force: bool = False) -> Path:
    """Refuse to overwrite an existing ``path`` unless ``force``; return it as a Path."""
    path = Path(path)
    if path.exists() and not force:
        raise InputError(f"{path}: already exists (use --force to overwrite)")
    return path


REASONS = {errno.EROFS: "read-only file system", errno.ENOSPC: "no space left on the device",
           errno.EDQUOT: "disk quota exceeded", errno.ENOTDIR: "a part of the path is a file, not a folder",
           errno.EACCES: "permission denied", errno.EPERM: "operation not permitted",
           errno.EISDIR: "is a folder", errno.ENAMETOOLONG: "name too long"}


def os_error_reason(e: OSError) -> str:
    """A short reason for a file-system error: "read-only file system", "no space left on the device", ..."""
    return REASONS.get(e.errno) or (e.strerror or str(e)).lower()


def check_output_dir(path, force: bool = False) -> Path:
    """Before any work: refuse an output folder that exists (without ``force``), is a file, or cannot
    be created and written. One-line :class:`OutputError` naming it; nothing is written."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputError(f"{path}: exists and is not a folder (choose another output folder, or remove it)")
    check_writable(path, force)
    parent = path.absolute().parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise OutputError(f"{path}: cannot be created ({parent} is a file, not a folder); nothing was written")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".studio-probe-", dir=parent))
    except OSError as e:
        raise OutputError(f"{path}: cannot be written ({os_error_reason(e)} at {parent}); "
                          "nothing was written") from None
    return path


IN_FLIGHT: set[str] = set()  # temporary files being written now, for an exit that skips cleanups (studio.interrupts)


@contextmanager
def atomic_path(path, force: bool = True):
    """Yield a temporary path beside ``path``; on success rename it over ``path`` atomically.

    On any error or interrupt the temporary file is removed, so ``path`` is either its old self or
    complete. An OSError is raised again naming ``path`` (not the temporary name).
    """
    path = check_writable(path, force)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        while tmp is None:
            # the name is chosen, and put in IN_FLIGHT, before the file exists, so an interrupt at any
            # point after its creation finds it named (tempfile.mkstemp returns the name after some
            # Python code, where Ctrl-C in a loop of writes left the file behind once in 12 tries)
            tmp = str(path.parent / f".{path.stem}.{os.urandom(5).hex()}{path.suffix or '.tmp'}")
            IN_FLIGHT.add(tmp)
            try:  # 0666 less the umask: the usual permissions
                os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o666))
            except FileExistsError:  # someone else's file: not ours to remove
                IN_FLIGHT.discard(tmp)
                tmp = None
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException as e:
        if tmp is not None and os.path.exists(tmp):
            os.remove(tmp)
        if isinstance(e, OSError) and e.errno is not None:
            raise OSError(e.errno, e.strerror, str(path)) from None
        raise
    finally:
        IN_FLIGHT.discard(tmp)


def replace_folder(new, out) -> Path:
    """Move the finished folder ``new`` to ``out``, replacing an earlier ``out``: two renames (the
    earlier one aside, then the new one in), so ``out`` is never half one run and half another."""
    new, out = Path(new), Path(out)
    if out.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
        os.replace(out, old / out.name)
        os.replace(new, out)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(new, out)
    return out


def read_json(path, what: str = "file"):
    """The JSON value in ``path``; one-line InputError if it is missing or not valid JSON.

    ``what`` names the file in the message, e.g. "scene file" -> "PATH: scene file not found".
    """
    import math

    path = Path(path)
    try:
        return json.loads(path.read_text(), parse_constant=lambda c: math.nan)
    except (FileNotFoundError, IsADirectoryError):
        raise InputError(f"{path}: {what} not found") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise InputError(f"{path}: not valid JSON ({e})") from None
    except RecursionError:
        raise InputError(f"{path}: not valid JSON (nested too deeply)") from None


def write_text_atomic(path, text: str, force: bool = True) -> Path:
    """Write ``text`` to ``path`` atomically."""
    with atomic_path(path, force) as tmp:
        tmp.write_text(text)
    return Path(path)


def json_nulls(obj):
    """``obj`` with every NaN float (numpy scalars included) replaced by None, in nested dicts,
    lists and tuples: an undefined metric (e.g. the IoU of two empty masks) is written as null."""
    if isinstance(obj, float):  # np.float64 is a float too
        return None if obj != obj else obj
    if isinstance(obj, dict):
        return {k: json_nulls(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_nulls(v) for v in obj]
    return obj


def write_json_atomic(path, obj, force: bool = True) -> Path:
    """Write ``obj`` as indented JSON to ``path`` atomically; NaN is written as null (:func:`json_nulls`)."""
    return write_text_atomic(path, json.dumps(json_nulls(obj), indent=2) + "\n", force)


def write_image_atomic(path, image, force: bool = True) -> Path:
    """Write an image (H, W[, 3]) uint8 with OpenCV (PNG/JPG by suffix) atomically. RGB input."""
    import cv2
    import numpy as np

    img = np.asarray(image)
    if img.ndim == 3 and img.shape[2] == 3:
        img = img[:, :, ::-1]
    elif img.ndim == 3 and img.shape[2] == 4:
        img = img[:, :, [2, 1, 0, 3]]
    ok, data = cv2.imencode(Path(path).suffix or ".png", np.ascontiguousarray(img))
    if not ok:
        raise InputError(f"{path}: could not encode the image")
    with atomic_path(path, force) as tmp:
        tmp.write_bytes(data.tobytes())  # not cv2.imwrite: a full disk then raises OSError, with its reason
    return Path(path)
