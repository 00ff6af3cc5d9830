"""calib.json: load, validate and save a rig of cameras.

Schema (version 1; metres, world Z up, see :mod:`calib.camera` for conventions)::

    {"version": 1, "units": "m", "world_up": [0, 0, 1],
     "floor": {"normal": [0, 0, 1], "offset": 0.0},          # optional
     "cameras": {"cam00": {"image_size": [W, H],
                           "K": [[fx, s, cx], [0, fy, cy], [0, 0, 1]],
                           "dist": [k1, k2, p1, p2, k3],         # optional, default zeros
                           "R": [[...], [...], [...]],           # cam_from_world rotation
                           "t": [x, y, z]}}}                     # cam_from_world translation

A missing ``floor`` means "unknown": ``Rig.floor`` is None and ``studio process``
estimates it from the hulls (and says so). ``units`` is the unit of every length in the
file (``m``, ``dm``, ``cm`` or ``mm``); the cameras stay in the file's frame and unit, and
:class:`calib.similarity.Similarity` maps them once to the internal world (metres, Z up,
floor z = 0).
"""

from __future__ import annotations

import json
import math
import numbers
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from calib.camera import Camera
from calib.errors import CalibError
from calib.fileio import write_json_atomic
from calib.plane import Plane
from calib.similarity import metres_per_unit

REQUIRED = ("image_size", "K", "R", "t")


@dataclass(frozen=True, eq=False)
class Rig:
    """A set of named cameras sharing one world frame, plus the floor if known.

    Attributes:
        cameras: name -> Camera, in file order.
        floor: the floor plane, or None when calib.json does not give one.
        up: (3,) float, world up (default +Z).
        units: the unit of the file's lengths (``m``, ``dm``, ``cm``, ``mm``).
    """

    cameras: dict[str, Camera]
    floor: Plane | None = None
    up: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    units: str = "m"

    def __post_init__(self):
        metres_per_unit(self.units, "calibration")
        for name, cam in self.cameras.items():
            if cam.name != name:
                raise CalibError(f"camera {name!r}: its name field says {cam.name!r}")
        up = np.asarray(self.up, float)
        if up.shape != (3,) or not np.all(np.isfinite(up)) or np.linalg.norm(up) < 1e-9:
            raise CalibError(f"world_up must be three finite numbers, not all zero; got {up.tolist()}")
        norm = np.linalg.norm(up)  # a unit up is kept as it is, so that saving and loading is exact
        if abs(norm - 1.0) > 1e-12:
            up = up / np.abs(up).max()  # first to about 1: the norm of a huge vector would overflow
            up = up / np.linalg.norm(up)
        object.__setattr__(self, "up", up)

    @property
    def names(self) -> list[str]:
        return list(self.cameras)

    def __getitem__(self, name: str) -> Camera:
        try:
            return self.cameras[name]
        except KeyError:
            raise CalibError(f"camera {name!r} is not in the calibration (it has {', '.join(self.cameras)})") from None

    def __len__(self) -> int:
        return len(self.cameras)

    def floor_or_default(self) -> Plane:
        return self.floor if self.floor is not None else Plane(self.up, 0.0)

    def subset(self, names) -> "Rig":
        return Rig({n: self[n] for n in names}, self.floor, self.up, self.units)

    @property
    def metres_per_unit(self) -> float:
        return metres_per_unit(self.units)


def _not_a_number(v) -> str | None:
    """Why the JSON value ``v`` is not a number (None if it is one): a quoted "188", true, null, an object."""
    if isinstance(v, (bool, np.bool_)):
        return f"{str(v).lower()}, not a number"
    if isinstance(v, numbers.Real):
        return None
    if isinstance(v, str):
        return f"the string {v[:20]!r}, not a number (write numbers without quotes)"
    return "null, not a number" if v is None else f"a {type(v).__name__}, not a number"


def _finite(value, where: str):
    """A JSON number or (nested) list of numbers -> float array; a one-line CalibError naming
    ``where`` for anything else (numbers given as strings included), or for NaN and infinity."""
    stack = [value]
    while stack:
        v = stack.pop()
        if isinstance(v, (list, tuple)):
            stack.extend(v)
        elif isinstance(v, np.ndarray):
            stack.extend(v.ravel().tolist())
        elif (why := _not_a_number(v)) is not None:
            raise CalibError(f"{where} holds {why}")
    try:
        arr = np.asarray(value, dtype=float)
    except OverflowError:
        raise CalibError(f"{where} holds a number too large for a float") from None
    except (TypeError, ValueError):
        raise CalibError(f"{where} is not a number or a regular array of numbers") from None
    if not np.all(np.isfinite(arr)):
        raise CalibError(f"{where} contains NaN or infinity")
    return arr


def camera_from_dict(name: str, d: dict, source: str = "calib.json") -> Camera:
    """One camera entry -> Camera, with one-line errors naming the file, camera and field."""
    if not isinstance(d, dict):
        raise CalibError(f"{source}: camera {name!r} is not an object")
    for key in REQUIRED:
        if key not in d:
            raise CalibError(f"{source}: camera {name!r} is missing the key {key!r}")
    try:
        fields = {k: _finite(d[k], f"{source}: camera {name!r} field {k!r}") for k in REQUIRED}
        dist = _finite(d.get("dist", [0, 0, 0, 0, 0]), f"{source}: camera {name!r} field 'dist'")
        size = fields["image_size"]
        if size.shape != (2,) or np.any(size != np.round(size)):
            raise CalibError(f"{source}: camera {name!r} field 'image_size' must be [W, H] integers")
        return Camera(K=fields["K"], R=fields["R"], t=fields["t"], dist=dist,
                      image_size=(int(size[0]), int(size[1])), name=name)
    except CalibError as e:
        msg = str(e)
        raise CalibError(msg if msg.startswith(source) else f"{source}: {msg}") from None
    except (TypeError, ValueError) as e:
        raise CalibError(f"{source}: camera {name!r} has a malformed field ({e})") from None


def camera_to_dict(cam: Camera) -> dict:
    return {"image_size": list(cam.image_size), "K": cam.K.tolist(), "dist": cam.dist.tolist(),
            "R": cam.R.tolist(), "t": cam.t.tolist()}


def rig_from_dict(d: dict, source: str = "calib.json") -> Rig:
    if not isinstance(d, dict) or "cameras" not in d:
        raise CalibError(f"{source}: missing the key 'cameras'")
    if d.get("version", 1) != 1:
        raise CalibError(f"{source}: unsupported version {d.get('version')!r} (this tool reads version 1)")
    units = d.get("units", "m")
    metres_per_unit(units, source)
    cams = d["cameras"]
    if not isinstance(cams, dict) or not cams:
        raise CalibError(f"{source}: 'cameras' must be a non-empty object")
    cameras = {str(n): camera_from_dict(str(n), c, source) for n, c in cams.items()}
    floor = None
    if d.get("floor") is not None:
        f = d["floor"]
        if not isinstance(f, dict) or "normal" not in f:
            raise CalibError(f"{source}: 'floor' needs 'normal' and 'offset'")
        offset = _finite(f.get("offset", 0.0), f"{source}: floor offset")
        if offset.shape != ():
            raise CalibError(f"{source}: floor offset must be one number")
        try:
            floor = Plane(_finite(f["normal"], f"{source}: floor normal"), float(offset))
        except CalibError as e:
            msg = str(e)
            raise CalibError(msg if msg.startswith(source) else f"{source}: {msg}") from None
    up = _finite(d.get("world_up", [0, 0, 1]), f"{source}: world_up")
    try:
        return Rig(cameras, floor, up, units)
    except CalibError as e:
        raise CalibError(f"{source}: {e}") from None


def rig_to_dict(rig: Rig) -> dict:
    d = {"version": 1, "units": rig.units, "world_up": [float(v) for v in rig.up]}
    if rig.floor is not None:
        d["floor"] = rig.floor.to_dict()
    d["cameras"] = {n: camera_to_dict(c) for n, c in rig.cameras.items()}
    return d


def load_calib(path) -> Rig:
    """Read and validate calib.json; every problem is a one-line :class:`CalibError`."""
    path = Path(path)
    if not path.is_file():
        raise CalibError(f"{path}: no such calibration file")
    try:
        d = json.loads(path.read_text(), parse_constant=lambda c: math.nan)
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise CalibError(f"{path}: not valid JSON ({e})") from None
    except RecursionError:
        raise CalibError(f"{path}: not valid JSON (nested too deeply)") from None
    except OSError as e:
        raise CalibError(f"{path}: cannot read the calibration file ({e.strerror})") from None
    return rig_from_dict(d, str(path))


def save_calib(rig: Rig, path, force: bool = False) -> Path:
    """Write ``rig`` to ``path`` atomically; refuses to overwrite without ``force``."""
    return write_json_atomic(path, rig_to_dict(rig), force=force)
