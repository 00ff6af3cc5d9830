"""The pose and body sweeps' sequences: other characters filmed like the stressed sequence.

Each entry of :data:`studio.bench.stress.sweeps.BODIES` names a character, a motion, a pose offset
(:mod:`studio.synth.posed`) and body proportions beyond the training ranges
(:class:`studio.synth.makehuman.proportions.Proportions`); :func:`write_body_sequence` films it
with a staggered ring of the stressed sequence's camera count and image size, masks only.
"""

from __future__ import annotations

from pathlib import Path

from studio.synth.characters import MAKEHUMAN_PREFIX, make_character
from studio.synth.ring import RingSpec
from studio.synth.sequence import SequenceSpec, write_sequence


def body_character(character: str, motion: str | None, pose: str | None, proportions: dict | None):
    """The :class:`studio.synth.character.Character` of one BODIES entry."""
    if proportions is None:
        return make_character(character, motion, pose=pose)
    from studio.synth.makehuman import MakeHumanCharacter, body_params
    from studio.synth.makehuman.proportions import Proportions

    body = character.removeprefix(MAKEHUMAN_PREFIX)
    base = make_character(character, motion)  # validates the body and picks the default motion
    return MakeHumanCharacter(body_params(body), base.motion, name=f"{character}+reshaped",
                              proportions=Proportions(dict(proportions)))


def write_body_sequence(out: Path, character: str, motion: str | None, pose: str | None, proportions: dict | None,
                        frames: int, cameras: int, image_size: tuple[int, int], seed: int = 0) -> Path:
    """Film one BODIES entry into the sequence folder ``out`` (masks and truth, no RGB); returns ``out``."""
    ring = RingSpec(n=cameras, image_size=tuple(image_size))
    write_sequence(out, body_character(character, motion, pose, proportions),
                   SequenceSpec(frames=frames, ring=ring, seed=seed, rgb_cameras=()), force=True)
    return Path(out)
