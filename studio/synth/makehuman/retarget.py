"""Retargeting BVH motion capture onto the MakeHuman body skeleton (default.mhskel body bones).

Each target bone copies the world-space rotation of its source joint relative to that
joint's rest orientation, after a rest-pose alignment: the minimal rotation that turns
the target bone's rest direction onto the source bone's rest direction (so an A-pose
body follows a T-pose skeleton). Bones without a source follow their parent rigidly.
The source frame is found from the rest skeleton (up = feet to head, left = right hip
to left hip) and mapped onto the world frame (Z up, body's left +X, facing -Y).
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from calib.errors import InputError
from ..bvh import Bvh, read_bvh
from .assets import MOTION_DIR, body_data
from .params import BodyParams
from .shape import joints, morphed_base, to_world


def _sided(pairs: dict[str, tuple[str, str | None]], left: str, right: str) -> dict:
    """Expand "{s}" templates into .L/.R target bones and left/right source names."""
    out = {}
    for tgt, (src, child) in pairs.items():
        for side, s in (("L", left), ("R", right)):
            out[tgt.format(s=side)] = (src.format(s=s), child.format(s=s) if child else None)
    return out


def _limbs(clav, arm, fore, hand, thigh, shin, foot, toe) -> dict:
    return {"clavicle.{s}": (clav, arm), "upperarm01.{s}": (arm, fore),
            "upperarm02.{s}": (arm, fore), "lowerarm01.{s}": (fore, hand),
            "lowerarm02.{s}": (fore, hand), "wrist.{s}": (hand, None),
            "upperleg01.{s}": (thigh, shin), "upperleg02.{s}": (thigh, shin),
            "lowerleg01.{s}": (shin, foot), "lowerleg02.{s}": (shin, foot), "foot.{s}": (foot, toe)}


# target bone -> (source joint, source joint giving the bone direction or None)
SKELETON_MAPS = {
    "cmu": {"root": ("Hips", None), "spine05": ("LowerBack", None), "spine04": ("LowerBack", None),
            "spine03": ("Spine", None), "spine02": ("Spine", None), "spine01": ("Spine1", None),
            "neck01": ("Neck", None), "neck02": ("Neck", None), "neck03": ("Neck1", None),
            "head": ("Head", None),
            **_sided(_limbs("{s}Shoulder", "{s}Arm", "{s}ForeArm", "{s}Hand", "{s}UpLeg",
                            "{s}Leg", "{s}Foot", "{s}ToeBase"), "Left", "Right")},
    "daz": {"root": ("hip", None), "spine05": ("abdomen", None), "spine04": ("abdomen", None),
            "spine03": ("chest", None), "spine02": ("chest", None), "spine01": ("chest", None),
            "neck01": ("neck", None), "neck02": ("neck", None), "neck03": ("neck", None),
            "head": ("head", None),
            **_sided(_limbs("{s}collar", "{s}shldr", "{s}forearm", "{s}hand", "{s}thigh",
                            "{s}shin", "{s}foot", "{s}foot_end"), "l", "r")},
    "makehuman_old": {"root": ("Root", None), "spine05": ("Spine1", None), "spine04": ("Spine1", None),
                      "spine03": ("Spine2", None), "spine02": ("Spine2", None),
                      "spine01": ("Spine3", None), "neck01": ("Neck", None),
                      "neck02": ("Neck", None), "neck03": ("Neck", None), "head": ("Head", None),
                      "pelvis.L": ("Hips", None), "pelvis.R": ("Hips", None),
                      **_sided(_limbs("Clavicle_{s}", "UpArm_{s}", "LoArm_{s}", "Hand_{s}",
                                      "UpLeg_{s}", "LoLeg_{s}", "Foot_{s}", "Toe_{s}"), "L", "R")},
}
# names of the (head, left foot, right foot, left hip, right hip) joints per skeleton
LANDMARKS = {"cmu": ("Head", "LeftFoot", "RightFoot", "LeftUpLeg", "RightUpLeg"),
             "daz": ("head", "lfoot", "rfoot", "lthigh", "rthigh"),
             "makehuman_old": ("Head", "Foot_L", "Foot_R", "UpLeg_L", "UpLeg_R")}
T_POSE_FIRST = {"cmu": True, "daz": True, "makehuman_old": False}   # frame 1 a T-pose reference


@dataclass(frozen=True)
class Motion:
    """A clip retargeted to the MakeHuman body bones (``BODY_BONES`` order of body.npz).

    local: ``(F, B, 3, 3)`` each bone's rotation relative to its parent, in rest-aligned world
        axes (identity = the MakeHuman rest pose).
    root: ``(F, 3)`` root displacement in world axes, in units of the source's hip height
        (scale by the body's hip height); horizontally centred on the clip's path.
    """

    name: str
    fps: float
    local: np.ndarray
    root: np.ndarray
    source: str

    @property
    def n_frames(self) -> int:
        return int(self.local.shape[0])


def detect_skeleton(bvh: Bvh) -> str:
    """Which of SKELETON_MAPS names ``bvh``'s joints; raise InputError if none does."""
    for kind, mapping in SKELETON_MAPS.items():
        needed = {s for s, c in mapping.values()} | {c for s, c in mapping.values() if c}
        if needed <= set(bvh.names):
            return kind
    raise InputError(f"{bvh.path}: unknown BVH skeleton (not CMU, Daz or old MakeHuman joint names)")


def source_frame(bvh: Bvh, kind: str) -> tuple[np.ndarray, float]:
    """Rotation ``(3, 3)`` from the BVH frame to world axes, and the source hip height (file units)."""
    rest = bvh.rest_positions()
    head, lfoot, rfoot, lhip, rhip = (rest[bvh.index(n)] for n in LANDMARKS[kind])
    up = head - (lfoot + rfoot) / 2
    up /= np.linalg.norm(up)
    left = lhip - rhip
    left -= up * (left @ up)
    left /= np.linalg.norm(left)
    src = np.stack([left, up, np.cross(left, up)], axis=1)          # columns: left, up, forward
    world = np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]]).T       # left +X, up +Z, forward -Y
    hip_height = float((rest[0] - (lfoot + rfoot) / 2) @ up)
    return world @ src.T, hip_height


def _align(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(3, 3)`` minimal rotation taking direction ``a`` onto direction ``b``."""
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    v, c = np.cross(a, b), float(a @ b)
    k = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + k + k @ k / (1.0 + c) if c > -0.999999 else -np.eye(3)


@functools.lru_cache(maxsize=1)
def _target_rest() -> tuple[np.ndarray, np.ndarray]:
    """Default body's bone heads and tails ``(B, 3)``, world."""
    base = morphed_base(BodyParams())
    return to_world(joints(base, "head")), to_world(joints(base, "tail"))


def retarget(bvh: Bvh, name: str) -> Motion:
    """Retarget a parsed BVH clip onto the MakeHuman body bones."""
    kind = detect_skeleton(bvh)
    rot, hip_h = source_frame(bvh, kind)
    first = 1 if T_POSE_FIRST[kind] and bvh.n_frames > 1 else 0
    glob_src = rot @ bvh.global_rotations()[first:] @ rot.T             # (F, J, 3, 3) world
    rest_src = bvh.rest_positions() @ rot.T
    d = body_data()
    names, parents = [str(n) for n in d["bone_names"]], d["bone_parents"]
    heads, tails = _target_rest()
    mapping = SKELETON_MAPS[kind]
    n_f = glob_src.shape[0]
    glob = np.empty((n_f, len(names), 3, 3))
    align = np.empty((len(names), 3, 3))
    for b, bone in enumerate(names):                                    # parents come first
        p = parents[b]
        if bone not in mapping:
            align[b] = align[p] if p >= 0 else np.eye(3)
            glob[:, b] = glob[:, p] if p >= 0 else np.eye(3)
            continue
        src, child = mapping[bone]
        s = bvh.index(src)
        if child is not None:
            align[b] = _align(tails[b] - heads[b], rest_src[bvh.index(child)] - rest_src[s])
        else:
            align[b] = align[p] if p >= 0 else np.eye(3)
        glob[:, b] = glob_src[:, s] @ align[b]
    local = glob.copy()
    has_parent = parents >= 0
    local[:, has_parent] = np.swapaxes(glob[:, parents[has_parent]], -1, -2) @ glob[:, has_parent]
    return Motion(name, round(bvh.fps, 3), local, _root_path(bvh, rot, hip_h, first), bvh.path)


def _root_path(bvh: Bvh, rot: np.ndarray, hip_h: float, first: int) -> np.ndarray:
    """``(F, 3)`` root displacement in hip heights, world axes, centred on the clip's path."""
    path = bvh.root_translation()[first:] @ rot.T / hip_h
    centre = (path.min(0) + path.max(0)) / 2
    centre[2] = np.median(path[:, 2])
    return path - centre


def motion_names() -> list[str]:
    """The shipped clips (studio/assets/motions/*.bvh): CMU walks and run, MakeHuman walks."""
    return sorted(p.stem for p in MOTION_DIR.glob("*.bvh"))


@functools.lru_cache(maxsize=16)
def load_motion(name: str) -> Motion:
    """A shipped clip by name, or any BVH file by path, retargeted to default.mhskel."""
    path = MOTION_DIR / f"{name}.bvh"
    if not path.exists():
        if name.endswith(".bvh"):
            from pathlib import Path
            return retarget(read_bvh(name), Path(name).stem)
        raise InputError(f"unknown motion {name!r}; shipped: {', '.join(motion_names())}")
    return retarget(read_bvh(path), name)
