"""``studio synth sequence OUT``: a calibrated synthetic studio sequence of an animated character;
an adapter over :mod:`studio.synth.sequence`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Optional

from studio.cliargs import Command, arg


def _check_pose(value: str) -> None:
    """``--pose``: a pose :func:`studio.synth.posed.parse_pose` reads."""
    from calib.errors import InputError
    from studio.synth.posed import parse_pose

    try:
        parse_pose(value)
    except InputError as e:
        raise InputError(f"--pose: {e}") from None


@dataclass
class SynthSequenceConfig:
    out: Path = arg("output sequence folder", positional=True)
    character: str = arg("CesiumMan, RobotExpressive, makehuman:<body_id>, or a .glb/.gltf file",
                         default="CesiumMan")
    motion: Optional[str] = arg("motion clip (default: the character's own; RobotExpressive: "
                                "Walking, Running, Dance, Idle, ...; makehuman: cmu_35_01_walk, "
                                "mh_walk1, cmu_09_01_run, ...)", default=None)
    frames: int = arg("number of frames (the motion loops if shorter)", default=30)
    cameras: int = arg("number of cameras in the ring", default=8)
    size: str = arg("image size WxH", default="640x480")
    seed: int = arg("random seed of the camera ring", default=0)
    rgb_cameras: list[str] = arg("cameras that get Cycles RGB frames ('none' for masks only)",
                                 default_factory=lambda: ["cam00"])
    samples: int = arg("Cycles samples per pixel for RGB (denoised)", default=8)
    radius: list[float] = arg("ring radius range MIN MAX in metres", default_factory=lambda: [3.0, 5.0])
    camera_height: list[float] = arg("camera height range MIN MAX in metres", default_factory=lambda: [1.5, 3.0])
    height: Optional[float] = arg("the character's standing height in metres (default: the shipped character's "
                                  "own, or a glTF file's units as metres)", default=None)
    pose: Optional[str] = arg("a pose on top of the motion, makehuman bodies only: bend=DEG (forward at the "
                              "waist, 0-120) and/or arms=DEG (both arms raised sideways, 0-180: 90 level, 180 "
                              "overhead), e.g. bend=60,arms=120 (default: the motion alone)",
                              default=None, check=_check_pose)
    distortion: bool = arg("give the cameras mild random lens distortion", default=False)
    layout: Literal["staggered", "even"] = arg("ring layout: staggered spreads the silhouette directions "
                                               "(no two cameras face each other), even spreads the azimuths",
                                               default="staggered")
    check: bool = arg("afterwards, re-project the truth meshes and report the masks' IoU", default=False)
    force: bool = arg("replace an existing sequence at OUT", default=False)


def run_sequence(cfg: SynthSequenceConfig) -> dict:
    from studio.synth.sequence import run_synth_sequence

    return run_synth_sequence(cfg)


COMMANDS = [
    Command(("synth", "sequence"), SynthSequenceConfig, run_sequence,
            help="render a calibrated synthetic studio sequence (masks, RGB, calib.json, truth) of an animated character"),
]
