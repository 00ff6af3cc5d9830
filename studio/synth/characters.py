"""Build a :class:`~studio.synth.character.Character` from a command-line name.

Names: a shipped glTF character (``CesiumMan``, ``RobotExpressive``), a path to a
.glb/.gltf file, or ``makehuman:<body_id>`` (the MakeHuman CC0 body posed by a BVH motion).
A MakeHuman body may take a pose on top of its motion (:mod:`studio.synth.posed`).
"""

from __future__ import annotations

from calib.errors import InputError
from studio.synth.gltf import GLTF_ASSETS, GltfCharacter
from studio.synth.posed import PoseOffset, PosedCharacter, parse_pose

MAKEHUMAN_PREFIX = "makehuman:"
MAKEHUMAN_DEFAULT_MOTION = "cmu_35_01_walk"  # a level walk


def character_choices() -> list[str]:
    """The names ``make_character`` accepts, for help texts and errors."""
    return [*GLTF_ASSETS, f"{MAKEHUMAN_PREFIX}<body_id>", "<file>.glb"]


def _makehuman(body_id: str, motion: str | None):
    try:
        from studio.synth.makehuman import MakeHumanCharacter, body_ids, body_params, motion_names
    except ImportError:
        raise InputError("MakeHuman characters are not available in this build "
                         "(studio.synth.makehuman lacks MakeHumanCharacter)") from None
    if body_id not in body_ids():
        raise InputError(f"makehuman: no body {body_id!r} (it has {', '.join(body_ids())})")
    motions = motion_names()
    motion = motion or (MAKEHUMAN_DEFAULT_MOTION if MAKEHUMAN_DEFAULT_MOTION in motions else motions[0])
    if motion not in motions:
        raise InputError(f"makehuman: no motion {motion!r} (it has {', '.join(motions)})")
    return MakeHumanCharacter(body_params(body_id), motion, name=f"{MAKEHUMAN_PREFIX}{body_id}")


def make_character(name: str, motion: str | None = None, height: float | None = None,
                   pose: str | PoseOffset | None = None):
    """The character called ``name`` playing ``motion`` (None: its default motion), scaled to
    ``height`` metres (None: its own height; glTF characters only), with ``pose`` on top
    (``"bend=60,arms=120"`` or a :class:`~studio.synth.posed.PoseOffset`; None: the motion
    alone; MakeHuman bodies only): a :class:`~studio.synth.posed.PosedCharacter` then."""
    pose = parse_pose(pose)
    if name.lower().startswith(MAKEHUMAN_PREFIX):
        if height is not None:
            raise InputError(f"--height: {name} has the height of its body; choose another body id instead")
        character = _makehuman(name[len(MAKEHUMAN_PREFIX):], motion)
        return character if pose is None else PosedCharacter(character, pose)
    if pose is not None:
        raise InputError(f"--pose: {name} cannot take a pose ({pose.label or 'bend=0,arms=0'}); poses need a "
                         f"makehuman body ({MAKEHUMAN_PREFIX}<body_id>, its skeleton has the spine and arm bones)")
    return GltfCharacter(name, motion, height=height)
