"""The receiver scene's layout: a floor, two walls meeting in a corner and the Stanford Bunny.

Pure numpy: the same triangle meshes feed the Cycles scene (:mod:`studio.render.scene`)
and the ray-cast shadow masks (:mod:`studio.render.shadow_masks`), so both see exactly
the same geometry. World frame and units: calib/camera.py (Z up, floor z = 0).

The default layout follows the subject's root g and the key light L so that the
subject's shadow runs across the floor, onto the bunny and up the first wall; a
``scene.json`` overrides any part of it (:func:`load_layout`)::

    {"floor": {"size": 10, "center": [0, 0], "color": [0.8, 0.8, 0.8]},
     "walls": [{"start": [x, y], "end": [x, y], "height": 2.5}, ...],
     "wall_color": [0.7, 0.7, 0.7],
     "bunny": {"position": [x, y], "yaw_deg": 0, "height": 0.35, "color": [0.8, 0.45, 0.3]}}

``"bunny": null`` removes the bunny, ``"walls": []`` the walls.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from functools import lru_cache
from pathlib import Path

import numpy as np

from calib.errors import InputError
from calib.fileio import read_json
from studio.console import warn

BUNNY_PATH = Path(__file__).resolve().parents[1] / "assets" / "bunny" / "bunny.ply"
FLOOR_ID, BUNNY_ID = 0, 1  # receiver ids; walls are 2, 3, ...


@dataclass(frozen=True)
class Wall:
    """A vertical rectangle standing on the floor from ``start`` to ``end`` (x, y metres)."""

    start: tuple[float, float]
    end: tuple[float, float]
    height: float = 2.5


@dataclass(frozen=True)
class BunnyPlacement:
    """The bunny on the floor: ``position`` (x, y), turned by ``yaw_deg`` about Z, ``height`` metres tall."""

    position: tuple[float, float]
    yaw_deg: float = 0.0
    height: float = 0.35
    color: tuple[float, float, float] = (0.8, 0.45, 0.3)


@dataclass(frozen=True)
class Layout:
    """Everything the receivers need; colours are linear RGB albedos."""

    floor_center: tuple[float, float] = (0.0, 0.0)
    floor_size: float = 10.0
    floor_color: tuple[float, float, float] = (0.8, 0.8, 0.8)
    walls: tuple[Wall, ...] = ()
    wall_color: tuple[float, float, float] = (0.7, 0.7, 0.7)
    bunny: BunnyPlacement | None = None

    def to_json(self) -> dict:
        d = asdict(self)
        return {"floor": {"size": d["floor_size"], "center": list(d["floor_center"]),
                          "color": list(d["floor_color"])},
                "walls": [{"start": list(w["start"]), "end": list(w["end"]), "height": w["height"]}
                          for w in d["walls"]],
                "wall_color": list(d["wall_color"]),
                "bunny": None if self.bunny is None else {
                    "position": list(self.bunny.position), "yaw_deg": self.bunny.yaw_deg,
                    "height": self.bunny.height, "color": list(self.bunny.color)}}


@dataclass(frozen=True)
class Receiver:
    """One receiver mesh: (V, 3) float vertices, world; (F, 3) int faces; albedo; id."""

    name: str
    rid: int
    vertices: np.ndarray = field(repr=False)
    faces: np.ndarray = field(repr=False)
    color: tuple[float, float, float]


def _unit2(v) -> np.ndarray:
    v = np.asarray(v, float)[:2]
    n = np.linalg.norm(v)
    return v / n if n > 1e-9 else v * 0


def default_layout(g, h: float, light, camera_center) -> Layout:
    """The layout that puts the subject's shadow (root ``g`` (3,), height ``h``, key ``light`` (3,))
    across the floor, the bunny and a wall, with the camera (centre (3,), world) inside the corner."""
    g2, L2, C2 = (np.asarray(p, float)[:2] for p in (g, light, camera_center))
    d = _unit2(g2 - L2)  # the shadow's direction on the floor
    if not d.any():
        d = _unit2(g2 - C2) if _unit2(g2 - C2).any() else np.array([1.0, 0.0])
    p = np.array([-d[1], d[0]])
    rise = float(np.asarray(light, float)[2]) - h
    reach = np.linalg.norm(g2 - L2)
    shadow_len = min(h * reach / rise, 4.0) if rise > 0.05 * h else 4.0
    wall_dist = float(np.clip(0.75 * shadow_len, 0.9, 3.0))
    if (C2 - g2) @ d > wall_dist - 0.2:
        warn("render layout: the shadow points toward the camera; the wall goes behind the subject instead")
        d, p = -d, -p
        wall_dist = 1.5
    side = -1.0 if (C2 - g2) @ p > 0 else 1.0  # the side wall goes where the camera is not
    corner = g2 + wall_dist * d + side * 1.6 * p
    far_end = g2 + wall_dist * d - side * 2.6 * p
    back = corner - 4.5 * d
    bunny_dist = float(np.clip(0.45 * min(shadow_len, wall_dist), 0.35, wall_dist - 0.3))
    lateral = 0.12 * (-1.0 if (C2 - g2) @ p > 0 else 1.0)
    bunny = BunnyPlacement(position=tuple(g2 + bunny_dist * d + lateral * p),
                           yaw_deg=float(np.degrees(np.arctan2(-d[1], -d[0]))))
    return Layout(floor_center=tuple(g2), walls=(Wall(tuple(far_end), tuple(corner)),
                                                 Wall(tuple(corner), tuple(back))), bunny=bunny)


def _vec(value, n: int, what: str, path) -> tuple:
    arr = np.asarray(value, float).ravel()
    if arr.size != n or not np.all(np.isfinite(arr)):
        raise InputError(f"{path}: {what} must be {n} finite numbers, got {value!r}")
    return tuple(float(x) for x in arr)


def load_layout(path, base: Layout) -> Layout:
    """``base`` with the parts that the ``scene.json`` at ``path`` gives replaced (see module doc)."""
    path = Path(path)
    data = read_json(path, "scene file")
    if not isinstance(data, dict):
        raise InputError(f"{path}: expected a JSON object")
    out = base
    try:
        if "floor" in data:
            fl = data["floor"]
            out = replace(out, floor_size=float(fl.get("size", out.floor_size)),
                          floor_center=_vec(fl.get("center", out.floor_center), 2, "floor.center", path),
                          floor_color=_vec(fl.get("color", out.floor_color), 3, "floor.color", path))
        if "walls" in data:
            out = replace(out, walls=tuple(
                Wall(_vec(w["start"], 2, "wall start", path), _vec(w["end"], 2, "wall end", path),
                     float(w.get("height", 2.5))) for w in data["walls"]))
        if "wall_color" in data:
            out = replace(out, wall_color=_vec(data["wall_color"], 3, "wall_color", path))
        if "bunny" in data:
            b = data["bunny"]
            out = replace(out, bunny=None if b is None else BunnyPlacement(
                position=_vec(b.get("position", (base.bunny or BunnyPlacement((0, 0))).position), 2,
                              "bunny.position", path),
                yaw_deg=float(b.get("yaw_deg", 0.0)), height=float(b.get("height", 0.35)),
                color=_vec(b.get("color", BunnyPlacement((0, 0)).color), 3, "bunny.color", path)))
    except (KeyError, TypeError, ValueError, AttributeError) as e:
        raise InputError(f"{path}: bad scene layout entry ({e!r})") from None
    return out


@lru_cache(maxsize=1)
def bunny_mesh() -> tuple[np.ndarray, np.ndarray]:
    """The shipped bunny: ((V, 3) float, local: base on z = 0, centred in x/y; (F, 3) int)."""
    import trimesh

    if not BUNNY_PATH.is_file():
        raise InputError(f"{BUNNY_PATH}: the shipped bunny mesh is missing")
    m = trimesh.load(BUNNY_PATH, process=False, force="mesh")
    return np.asarray(m.vertices, float), np.asarray(m.faces, np.int64)


def _quad(a, b, c, d) -> tuple[np.ndarray, np.ndarray]:
    return np.array([a, b, c, d], float), np.array([[0, 1, 2], [0, 2, 3]], np.int64)


def receivers(layout: Layout) -> list[Receiver]:
    """The floor, the walls and the bunny as world-frame triangle meshes."""
    cx, cy = layout.floor_center
    s = 0.5 * layout.floor_size
    out = [Receiver("floor", FLOOR_ID, *_quad((cx - s, cy - s, 0), (cx + s, cy - s, 0),
                                              (cx + s, cy + s, 0), (cx - s, cy + s, 0)), layout.floor_color)]
    if layout.bunny is not None:
        b = layout.bunny
        v, f = bunny_mesh()
        scale = b.height / max(v[:, 2].max(), 1e-9)
        a = np.radians(b.yaw_deg)
        Rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
        out.append(Receiver("bunny", BUNNY_ID, (v * scale) @ Rz.T + [*b.position, 0.0], f, b.color))
    for i, w in enumerate(layout.walls):
        (x0, y0), (x1, y1) = w.start, w.end
        v, f = _quad((x0, y0, 0), (x1, y1, 0), (x1, y1, w.height), (x0, y0, w.height))
        out.append(Receiver(f"wall{i}", BUNNY_ID + 1 + i, v, f, layout.wall_color))
    return out
