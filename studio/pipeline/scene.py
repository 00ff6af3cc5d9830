"""The one scene every stage of ``studio process`` shares (docs/design.md, "Data flow").

:func:`build_scene` runs once, before any stage. It opens the sequence, finds the floor
(calib.json's, or one estimated from coarse hulls, and says which), and maps the whole
rig once, by one :class:`calib.similarity.Similarity`, into the *internal world*: metres,
Z up, the floor at z = 0. It then places the lights (given in the user's frame, or the
default key light), checks that the subject and the lights are plausible
(:mod:`studio.pipeline.plausible`) and what the renderer cannot do. Every stage receives the
:class:`Scene`; none falls back to a default plane, unit or up of its own.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from calib.errors import InputError
from calib.plane import Plane
from calib.similarity import Similarity, metres_per_unit, rotation_between
from recon.frame import HullOptions, carve_frame
from recon.subject import estimate_floor, lowest_point, ring_up
from studio.canonical.canonicalize import estimate_subject
from studio.console import info, progress, warn
from studio.pipeline.lights import default_light, light_names
from studio.pipeline.plausible import (check_camera, check_height, check_lights, full_masks, sample_subject,
                                       warn_full_masks)
from studio.render.lights import LightSpec
from studio.sequence import open_sequence
from studio.sequence.loader import Sequence

ALL_BUT_MONO = "all-but-mono"
FLOOR_FRAMES = 30   # frames whose coarse hulls estimate a missing floor
COARSE = 48         # R of those coarse hulls


@dataclass
class SceneRequest:
    """What the user asked for; lengths and positions in the calibration's own frame and unit.

    Attributes:
        seq_dir: the sequence folder; cameras: calib.json (default ``seq_dir/calib.json``).
        camera: the monocular (and render) camera, or None: the first with RGB frames.
        hull_cameras: the hull's cameras: names, ``["all-but-mono"]``, or None for all.
        lights: user-frame lights, or None for the default key light (no light without
            a monocular camera, e.g. ``studio recon`` given none).
        frames: frame indices, or None for all.
        units: the calibration's length unit, or None: calib.json's ``units``.
        outside: the hull's rule for voxels outside a camera's image ("keep" or "carve").
        needs_mono: whether a monocular camera is part of the job.
        only: open only these cameras of the sequence (None: every camera folder).
    """

    seq_dir: Path
    cameras: Path | None = None
    camera: str | None = None
    hull_cameras: list[str] | None = None
    lights: list[LightSpec] | None = None
    frames: list[int] | None = None
    units: str | None = None
    outside: str = "keep"
    needs_mono: bool = True
    only: list[str] | None = None


@dataclass(eq=False)
class Scene:
    """The world of one run. Everything here is in the internal world (metres, Z up, floor z = 0).

    Attributes:
        seq: the sequence with its cameras (and truth) mapped into the internal world.
        to_world: internal from the calibration's frame (``x_int = s R x_user + t``).
        units: the calibration's unit.
        floor_how: one line: where the floor came from.
        floor_estimated: True when recon estimated the floor.
        mono: the monocular camera's name, or None.
        hull_cameras: the names of the cameras that build the hull.
        frames: the frame indices to process (the monocular mask is non-empty in each).
        lights: the lights, internal world.
        skipped: frame -> why it was left out before any stage ran.
    """

    seq: Sequence
    to_world: Similarity
    units: str
    floor_how: str
    floor_estimated: bool
    mono: str | None
    hull_cameras: list[str]
    frames: list[int]
    lights: list[LightSpec]
    skipped: dict[int, str] = field(default_factory=dict)

    floor = Plane.floor()
    up = np.array([0.0, 0.0, 1.0])

    @property
    def light_positions(self) -> np.ndarray:
        """(K, 3) float, internal world."""
        return np.array([s.L for s in self.lights]).reshape(-1, 3)

    @property
    def light_names(self) -> list[str]:
        return [s.name for s in self.lights]

    def hull_cams(self) -> list:
        """The hull's cameras (internal world), in calib order."""
        return [self.seq.rig[n] for n in self.hull_cameras]

    def with_lights(self, lights: list[LightSpec]) -> "Scene":
        return replace(self, lights=list(lights))

    def to_user(self, points) -> np.ndarray:
        """(N, 3) or (3,) internal -> the calibration's frame and unit."""
        return self.to_world.inverse().points(points)

    def to_dict(self) -> dict:
        """``scene.json``: the transform, floor and lights, both in the user's frame and internally."""
        back = self.to_world.inverse()
        return {"sequence": str(self.seq.root), "units": self.units, "world_from_user": self.to_world.to_dict(),
                "floor_user": back.plane(self.floor).to_dict(), "floor_how": self.floor_how,
                "floor_estimated": self.floor_estimated, "mono": self.mono, "hull_cameras": self.hull_cameras,
                "frames": self.frames, "skipped": {str(f): w for f, w in self.skipped.items()},
                "lights": [{"name": s.name, "position": list(s.position),
                            "position_user": back.points(s.L).tolist(), "kind": s.kind, "radius": s.radius}
                           for s in self.lights]}


def build_scene(req: SceneRequest) -> Scene:
    """The scene of ``req`` (module docstring); one-line InputError on any problem."""
    seq = open_sequence(req.seq_dir, req.cameras, req.only)
    mono = choose_camera(seq, req.camera) if req.needs_mono else req.camera
    hull_names = hull_cameras(seq, req.hull_cameras, mono)
    units = req.units or seq.rig.units
    scaled = Similarity(metres_per_unit(units, "--units" if req.units else str(seq.calib_path)))
    frames = _requested_frames(seq, req.frames)
    floor, how, estimated = _floor(seq.aligned(scaled), hull_names, frames, req.outside)
    level = Similarity.aligning(floor)
    to_world = Similarity(scaled.scale, level.rotation, level.translation)
    world = seq.aligned(to_world)
    usable, skipped = _mono_frames(world, mono, frames, hull_names)
    lights = _lights(req.lights, to_world, world, mono, usable)
    _check_plausible(req, world, units, mono, hull_names, usable, lights)
    if not to_world.is_identity:
        info(f"scene: calibration in {units}, mapped to the internal world (metres, Z up, floor z = 0)")
    return Scene(world, to_world, units, how, estimated, mono, hull_names, usable, lights, skipped)


def choose_camera(seq, requested: str | None) -> str:
    """The monocular camera: the requested one, else the first with RGB frames, else the first."""
    if requested is not None:
        seq.camera(requested)  # validates the name
        return requested
    with_rgb = [n for n in seq.names if seq.has_images(n)]
    return (with_rgb or seq.names)[0]


def hull_cameras(seq, requested: list[str] | None, mono: str | None) -> list[str]:
    """The hull's cameras: all, ``all-but-mono``, or the named ones (validated), in calib order."""
    if not requested:
        return list(seq.names)
    if list(requested) == [ALL_BUT_MONO]:
        if mono is None:
            raise InputError(f"--hull-cameras {ALL_BUT_MONO}: there is no monocular camera to leave out")
        names = [n for n in seq.names if n != mono]
    else:
        for n in requested:
            seq.camera(n)
        names = [n for n in seq.names if n in set(requested)]
    if len(names) < 2:
        raise InputError(f"--hull-cameras: a visual hull needs at least 2 cameras, got {names}")
    return names


def _requested_frames(seq, requested) -> list[int]:
    frames = list(seq.frames if requested is None else requested)
    missing = sorted(set(frames) - set(seq.frames))
    if missing:
        raise InputError(f"{seq.root}: no frame(s) {missing[:5]} (it has {seq.frames[0]}-{seq.frames[-1]})")
    return frames


def _mono_frames(seq, mono, frames, hull_names) -> tuple[list[int], dict[int, str]]:
    """The frames whose monocular mask is non-empty, and why the others are left out (said in one
    line); masks that fill the image are reported here when the hull stage does not read them."""
    if mono is None:
        return frames, {}
    skipped, full = {}, {}
    for f in frames:
        mask = seq.mask(mono, f)
        if not mask.any():
            skipped[f] = f"the mask is empty in the monocular camera {mono}"
        full.update(full_masks([mono], [mask], f))
    if len(skipped) == len(frames):
        raise InputError(f"{seq.root}: camera {mono!r} has an empty mask in every requested frame")
    if skipped:
        listed = ", ".join(f"{f:06d}" for f in sorted(skipped)[:10]) + (" ..." if len(skipped) > 10 else "")
        warn(f"{len(skipped)} frame(s) have an empty mask in the monocular camera {mono}, skipped "
             f"(listed in 'skipped' of the outputs): {listed}")
    if mono not in hull_names:
        warn_full_masks(full)
    return [f for f in frames if f not in skipped], skipped


def _check_plausible(req: SceneRequest, world, units: str, mono, hull_names, frames, lights) -> None:
    """The subject's height, the user's lights and the monocular camera (:mod:`studio.pipeline.plausible`),
    on coarse hulls of a few frames."""
    samples = sample_subject(world, hull_names, frames, COARSE)
    fix = ("pass the right --units ({unit})" if req.units else
           f'set "units": "{{unit}}" in {world.calib_path} (or pass --units {{unit}})')
    check_height(samples, units, fix)
    if req.lights:
        check_lights(lights, req.lights, samples)
    if mono is not None:
        check_camera(mono, world.rig[mono].center, samples)


def _floor(seq, names, frames, outside) -> tuple[Plane, str, bool]:
    """The calib's floor (metres, calib frame), or one estimated from coarse hulls of up to 30 frames."""
    if seq.rig.floor is not None:
        return seq.rig.floor, "floor from calib.json", False
    cams = [seq.rig[n] for n in names]
    if len(cams) < 2:
        how = "floor z = 0 assumed: calib.json gives none, and one camera cannot estimate it"
        warn(how)
        return Plane(seq.rig.up, 0.0), how, False
    pick = frames if len(frames) <= FLOOR_FRAMES else [
        frames[i] for i in np.linspace(0, len(frames) - 1, FLOOR_FRAMES).astype(int)]
    coarse = HullOptions(resolution=COARSE, outside=outside)
    level = _ring_frame(cams, seq.rig.up)
    cams = [level.camera(c) for c in cams]
    lows = []
    for f in progress(pick, total=len(pick), description="estimating the floor"):
        masks = [seq.mask(n, f) for n in names]
        if not all(m.any() for m in masks):
            continue
        try:
            hull, _ = carve_frame(cams, masks, coarse, None, where=f"frame {f}: ")
        except InputError:
            continue  # the hull stage reports this frame
        lows.append(lowest_point(hull.points(), Scene.up))
    if not lows:
        raise InputError(f"{seq.root}: no frame gives a visual hull, so the floor cannot be estimated "
                         "(give a 'floor' in calib.json)")
    est = estimate_floor(lows, cams, level.directions(seq.rig.up))
    plane = level.inverse().plane(est.plane)  # back in the calibration's frame (metres)
    n = plane.normal
    how = re.sub(r"normal \([^)]*\)", f"normal ({n[0]:.3f}, {n[1]:.3f}, {n[2]:.3f})", est.how, count=1)
    est = replace(est, plane=plane, how=how)
    info(est.how)
    return est.plane, est.how, True


def _ring_frame(cams, hint) -> Similarity:
    """A rotation into a frame fixed by the cameras alone: the ring's up to +Z, camera 0's heading to +X.

    The floor is estimated there, so that its coarse voxel grids, and so the estimate, do not
    depend on the frame the calibration came in.
    """
    up, _ = ring_up(cams, hint)
    R = rotation_between(up, [0.0, 0.0, 1.0])
    heading = R @ cams[0].forward
    yaw = -np.arctan2(heading[1], heading[0]) if np.hypot(heading[0], heading[1]) > 1e-6 else 0.0
    c, s = np.cos(yaw), np.sin(yaw)
    return Similarity(1.0, np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ R)


def _lights(requested, to_world: Similarity, seq, mono, frames) -> list[LightSpec]:
    """User-frame lights mapped into the internal world, or the default key light beside ``mono``."""
    if requested:
        return [replace(s, position=tuple(to_world.points(s.L)), radius=to_world.length(s.radius))
                for s in requested]
    if mono is None:
        return []
    cam = seq.rig[mono]
    est = estimate_subject(seq.mask(mono, frames[0]), cam, Plane.floor(), source=f"{mono} frame {frames[0]}")
    L = default_light(est.g, cam, Scene.up)
    return [LightSpec(position=tuple(L), name=light_names(1)[0])]
