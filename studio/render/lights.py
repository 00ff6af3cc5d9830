"""Light descriptions (numpy/JSON) and their Blender light objects.

A light is a point in the world (the L of docs/design.md) with a radius: 0 gives hard
shadows; a radius > 0 makes a sphere light (``kind="point"``) or a disc facing the
subject (``kind="area"``) whose soft shadows go through the same gobo. ``lights.json``::

    {"lights": [{"name": "key", "position": [x, y, z], "kind": "point", "radius": 0.0,
                 "power": null, "color": [1, 1, 1]}, ...]}

``power`` in watts; null picks one that lights the subject's surroundings at a fixed
exposure whatever the distance (inverse-square law).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from calib.errors import InputError
from calib.fileio import read_json

KINDS = ("point", "sphere", "area")
# irradiance target: power = EXPOSURE * distance^2 gives the floor near the subject a pixel
# value of about 0.6 (albedo 0.8) whatever the light's distance
POINT_EXPOSURE = 30.0


@dataclass(frozen=True)
class LightSpec:
    """One light: ``position`` (3,) world, ``kind`` in point/sphere/area, ``radius`` metres (0 = hard)."""

    position: tuple[float, float, float]
    name: str = "key"
    kind: str = "point"
    radius: float = 0.0
    power: float | None = None
    color: tuple[float, float, float] = (1.0, 1.0, 1.0)

    def __post_init__(self):
        if self.kind not in KINDS:
            raise InputError(f"light {self.name!r}: kind must be one of {', '.join(KINDS)}, got {self.kind!r}")
        if not (self.radius >= 0):
            raise InputError(f"light {self.name!r}: radius must be >= 0, got {self.radius}")
        if self.kind == "area" and self.radius <= 0:
            raise InputError(f"light {self.name!r}: an area light needs a radius > 0")
        pos = np.asarray(self.position, float).ravel()
        if pos.size != 3 or not np.all(np.isfinite(pos)):
            raise InputError(f"light {self.name!r}: position must be 3 finite numbers, got {self.position!r}")
        object.__setattr__(self, "position", tuple(float(x) for x in pos))

    @property
    def L(self) -> np.ndarray:
        """(3,) float, world: the light's centre."""
        return np.asarray(self.position, float)

    def watts(self, target) -> float:
        """The power in watts: ``power`` or, if None, one scaled by the squared distance to ``target`` (3,)."""
        if self.power is not None:
            return float(self.power)
        d2 = float(np.sum((self.L - np.asarray(target, float)) ** 2))
        # an area light sends its power into a hemisphere (on-axis intensity P / pi, a point light's P / 4 pi)
        return POINT_EXPOSURE * d2 * (0.25 if self.kind == "area" else 1.0)


def load_lights(path) -> list[LightSpec]:
    """The lights of a ``lights.json`` (module doc); InputError naming the file on bad input."""
    path = Path(path)
    data = read_json(path, "lights file")
    items = data.get("lights") if isinstance(data, dict) else data
    if not isinstance(items, list) or not items:
        raise InputError(f"{path}: expected {{\"lights\": [...]}} with at least one light")
    out = []
    for i, d in enumerate(items):
        try:
            out.append(LightSpec(position=d["position"], name=str(d.get("name", f"light{i}")),
                                 kind=d.get("kind", "point"), radius=float(d.get("radius", 0.0)),
                                 power=None if d.get("power") is None else float(d["power"]),
                                 color=tuple(float(c) for c in d.get("color", (1, 1, 1)))))
        except InputError as e:
            raise InputError(f"{path}: {e}") from None
        except (KeyError, TypeError, ValueError) as e:
            raise InputError(f"{path}: light {i} is malformed ({e!r})") from None
    names = [l.name for l in out]
    if len(set(names)) != len(names):
        raise InputError(f"{path}: light names must be unique, got {names}")
    return out


def new_light_object(scene, spec: LightSpec, collection=None):
    """A Blender light object for ``spec`` (placed later by :func:`update_light_object`)."""
    import bpy

    btype = "AREA" if spec.kind == "area" else "POINT"
    data = bpy.data.lights.new(spec.name, btype)
    obj = bpy.data.objects.new(spec.name, data)
    (collection or scene.collection).objects.link(obj)
    return obj


def update_light_object(obj, spec: LightSpec, target) -> None:
    """Move ``obj`` to ``spec``'s position, set its size, colour and power; an area light faces ``target`` (3,)."""
    from mathutils import Vector

    data = obj.data
    wanted = "AREA" if spec.kind == "area" else "POINT"
    if data.type != wanted:
        raise InputError(f"light {spec.name!r}: cannot turn a {data.type} light into {wanted} in place")
    obj.location = Vector(spec.L.tolist())
    data.color = spec.color
    data.energy = spec.watts(target)
    data.use_shadow = True
    if wanted == "POINT":
        data.shadow_soft_size = spec.radius
        if hasattr(data, "use_soft_falloff"):
            data.use_soft_falloff = False  # a true sphere light; no near-field fudge
    else:
        data.shape = "DISK"
        data.size = 2.0 * spec.radius
        direction = Vector((np.asarray(target, float) - spec.L).tolist())
        obj.rotation_mode = "QUATERNION"
        obj.rotation_quaternion = direction.to_track_quat("-Z", "Y")
