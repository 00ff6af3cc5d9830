"""Poses outside the training distribution: a MakeHuman body bent forward and with its arms raised.

A :class:`PoseOffset` adds two controlled offsets on top of a character's BVH motion:

- ``bend_deg`` B: a forward bend at the waist. B is split over the spine bones, most of it
  low (``BEND_BONES``: spine05 0.3, spine04 0.3, spine03 0.2, spine02 0.1, spine01 0.1), each
  a rotation about the bone's +X (the body's left at rest): the head goes forward (-Y,
  the body faces -Y at rest) and down, about a pivot near the hip joints. Bend 90 puts the
  upper body roughly level.
- ``arms_deg`` A: both arms raised sideways, in the body's frontal plane, from where the
  motion holds them. A is split over the shoulder chain (``ARM_BONES``: clavicle 0.15,
  shoulder01 0.15, upperarm01 0.7), about -Y for the left arm and +Y for the right. With
  the arms hanging (a walk), 90 holds them out level and 180 puts the hands above the head;
  the clavicle's share lifts the shoulders as a real arm raise does and keeps the raised
  hands apart.

Both go through :meth:`MakeHumanCharacter.pose_vertices`' perturbation: an axis-angle per
bone, in the bone's frame after the motion's rotation, so the offsets follow the body as
it turns. The bones and axes were chosen by looking at side and front views of the posed
body (tests/studio/test_synth_posed.py checks them against analytic expectations).

Floor: the offsets leave the legs alone, so the feet stay where the motion (and
``MakeHumanCharacter._clip_floor``) put them, on z = 0 in stance. The offsets can only lower
the body's lowest point: a deep bend with raised arms may reach below the feet. Per frame,
the posed body is lifted by however far its lowest point falls below
``min(0, the unposed body's lowest point)``, so nothing goes under the floor, and a pose
that stays clear of it is never moved.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from calib.errors import InputError

BEND_MAX_DEG = 120.0
ARMS_MAX_DEG = 180.0
# (bone, fraction of B), rotation about the bone's +X: the forward bend
BEND_BONES = (("spine05", 0.3), ("spine04", 0.3), ("spine03", 0.2), ("spine02", 0.1), ("spine01", 0.1))
# (bone without its .L/.R side, fraction of A), rotation about -Y (.L) and +Y (.R): the raise
ARM_BONES = (("clavicle", 0.15), ("shoulder01", 0.15), ("upperarm01", 0.7))
POSE_KEYS = {"bend": ("bend_deg", BEND_MAX_DEG), "arms": ("arms_deg", ARMS_MAX_DEG)}


def _check_degrees(key: str, value: float, where: str) -> float:
    limit = POSE_KEYS[key][1]
    if not (math.isfinite(value) and 0.0 <= value <= limit):
        raise InputError(f"{where}: {key} must be 0 to {limit:g} degrees, got {value:g}")
    return float(value)


@dataclass(frozen=True)
class PoseOffset:
    """A forward bend of ``bend_deg`` (0 to 120) and an arm raise of ``arms_deg`` (0 to 180), degrees."""

    bend_deg: float = 0.0
    arms_deg: float = 0.0

    def __post_init__(self):
        for key, (attr, _) in POSE_KEYS.items():
            value = getattr(self, attr)
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise InputError(f"pose: {key} must be a number of degrees, got {value!r}") from None
            object.__setattr__(self, attr, _check_degrees(key, value, "pose"))

    @property
    def is_zero(self) -> bool:
        return self.bend_deg == 0 and self.arms_deg == 0

    @property
    def label(self) -> str:
        """The pose as :func:`parse_pose` reads it, nonzero parts only: ``"bend=60,arms=120"`` ("" if none)."""
        parts = [(key, getattr(self, attr)) for key, (attr, _) in POSE_KEYS.items()]
        return ",".join(f"{key}={value:g}" for key, value in parts if value)

    def as_dict(self) -> dict[str, float]:
        """``{"bend_deg": B, "arms_deg": A}`` for metadata files."""
        return {"bend_deg": self.bend_deg, "arms_deg": self.arms_deg}


def parse_pose(spec: str | PoseOffset | None) -> PoseOffset | None:
    """``"bend=60,arms=120"`` -> ``PoseOffset(60, 120)`` (degrees; a key left out is 0).

    A :class:`PoseOffset` or None passes through. Errors are one-line :class:`InputError`\\ s
    naming the bad token: an unknown key, a missing ``=``, a value that is not a number or is
    outside its range, a key given twice.
    """
    if spec is None or isinstance(spec, PoseOffset):
        return spec
    text = str(spec).strip()
    if not text:
        raise InputError("pose: empty; expected bend=DEGREES,arms=DEGREES (e.g. bend=60,arms=120)")
    values: dict[str, float] = {}
    for token in (t.strip() for t in text.split(",")):
        where = f"pose {text!r}" if token == text else f"pose {text!r}, token {token!r}"
        key, eq, value = token.partition("=")
        key = key.strip().lower()
        if not eq:
            raise InputError(f"{where}: expected KEY=DEGREES with KEY one of {', '.join(POSE_KEYS)}")
        if key not in POSE_KEYS:
            raise InputError(f"{where}: unknown key {key!r} (the keys are {', '.join(POSE_KEYS)})")
        if key in values:
            raise InputError(f"{where}: {key} given twice")
        try:
            degrees = float(value)
        except ValueError:
            raise InputError(f"{where}: {value.strip()!r} is not a number of degrees") from None
        values[key] = _check_degrees(key, degrees, where)
    return PoseOffset(**{POSE_KEYS[k][0]: v for k, v in values.items()})


def pose_perturbation(bone_names: list[str], pose: PoseOffset) -> np.ndarray:
    """``(B, 3)`` axis-angle radians per bone (``bone_names`` order) that pose ``pose``; see the module docstring."""
    index = {name: i for i, name in enumerate(bone_names)}
    missing = [n for n in [b for b, _ in BEND_BONES] + [f"{b}.{s}" for b, _ in ARM_BONES for s in "LR"]
               if n not in index]
    if missing:
        raise InputError(f"pose: the skeleton lacks the bones {', '.join(missing)} (a MakeHuman body has them)")
    p = np.zeros((len(bone_names), 3))
    bend, arms = math.radians(pose.bend_deg), math.radians(pose.arms_deg)
    for bone, share in BEND_BONES:
        p[index[bone], 0] += share * bend
    for bone, share in ARM_BONES:
        p[index[f"{bone}.L"], 1] -= share * arms
        p[index[f"{bone}.R"], 1] += share * arms
    return p


class PosedCharacter:
    """A :class:`~studio.synth.makehuman.MakeHumanCharacter` playing its motion with a :class:`PoseOffset` on top.

    Implements :class:`studio.synth.character.Character`. ``name`` is the body's name with the
    pose, e.g. ``"makehuman:mh22+bend=60,arms=120"`` (a zero pose keeps the body's name and
    its exact vertices). ``base`` is the wrapped character, ``pose`` the offset.
    """

    def __init__(self, character, pose: PoseOffset | str):
        pose = parse_pose(pose)
        self.base = character
        self.pose = pose
        self.name = f"{character.name}+{pose.label}" if pose.label else character.name
        self.motion = character.motion
        self.faces = character.faces
        self.fps = character.fps
        self.n_frames = character.n_frames
        self.bone_names = character.bone_names
        self.perturbation = None if pose.is_zero else pose_perturbation(character.bone_names, pose)

    def vertices(self, frame: int) -> np.ndarray:
        """``(V, 3) float`` world vertices (metres, Z up) at ``frame``: the motion with the pose on top,
        lifted where it would reach below the floor (see the module docstring)."""
        if self.perturbation is None:
            return self.base.vertices(frame)
        v = self.base.pose_vertices(frame, self.perturbation)
        floor = min(0.0, float(self.base.vertices(frame)[:, 2].min()))
        lift = floor - float(v[:, 2].min())
        if lift > 0:
            v[:, 2] += lift
        return v
