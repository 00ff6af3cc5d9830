"""Build a :class:`~studio.synth.character.Character` from a command-line name.

Names: a shipped glTF character (``CesiumMan``, ``RobotExpressive``), a path to a
.glb/.gltf file, or ``makehuman:<body_id>`` (the MakeHuman CC0 body posed by a BVH motion).
"""

from __future__ import annotations

from calib.errors import InputError
from studio.synth.gltf import GLTF_ASSETS, GltfCharacter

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


def make_character(name: str, motion: str | None = None, height: float | None = None):
    """The character called ``name`` playing ``motion`` (None: its default motion), scaled to
    ``height`` metres (None: its own height; glTF characters only)."""
    if name.lower().startswith(MAKEHUMAN_PREFIX):
        if height is not None:
            raise InputError(f"--height: {name} has the height of its body; choose another body id instead")
        return _makehuman(name[len(MAKEHUMAN_PREFIX):], motion)

    return GltfCharacter(name, motion, height=height)
