"""``studio synth sequence OUT``: a calibrated synthetic studio sequence of an animated character."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Optional

from calib.errors import InputError
from studio.cliargs import Command, arg, parse_size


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
    height: list[float] = arg("camera height range MIN MAX in metres", default_factory=lambda: [1.5, 3.0])
    distortion: bool = arg("give the cameras mild random lens distortion", default=False)
    layout: Literal["staggered", "even"] = arg("ring layout: staggered spreads the silhouette directions "
                                               "(no two cameras face each other), even spreads the azimuths",
                                               default="staggered")
    check: bool = arg("afterwards, re-project the truth meshes and report the masks' IoU", default=False)
    force: bool = arg("replace an existing sequence at OUT", default=False)


def _range(values: list[float], name: str) -> tuple[float, float]:
    if len(values) != 2:
        raise InputError(f"--{name}: expected MIN MAX, got {len(values)} values")
    return float(values[0]), float(values[1])


def sequence_spec(cfg: SynthSequenceConfig):
    """The :class:`~studio.synth.sequence.SequenceSpec` that ``cfg`` asks for."""
    from studio.synth.ring import RingSpec
    from studio.synth.sequence import SequenceSpec

    rgb = () if [c.lower() for c in cfg.rgb_cameras] == ["none"] else tuple(cfg.rgb_cameras)
    if cfg.samples < 1:
        raise InputError(f"--samples must be at least 1, got {cfg.samples}")
    ring = RingSpec(n=cfg.cameras, radius=_range(cfg.radius, "radius"), height=_range(cfg.height, "height"),
                    layout=cfg.layout, image_size=parse_size(cfg.size), distortion=cfg.distortion)
    return SequenceSpec(frames=cfg.frames, ring=ring, seed=cfg.seed, rgb_cameras=rgb, samples=cfg.samples)


def run_sequence(cfg: SynthSequenceConfig) -> dict:
    from calib.fileio import check_writable
    from studio.console import info
    from studio.synth.characters import make_character
    from studio.synth.sequence import write_sequence

    spec = sequence_spec(cfg)
    check_writable(cfg.out, cfg.force)  # fail before the slow set-up
    character = make_character(cfg.character, cfg.motion)
    summary = write_sequence(cfg.out, character, spec, force=cfg.force)
    t = summary["timings_s"]
    info(f"wrote {cfg.out}: {spec.frames} frames x {len(summary['cameras'])} cameras "
         f"{spec.ring.image_size[0]}x{spec.ring.image_size[1]}, RGB for {', '.join(spec.rgb_cameras) or 'none'}; "
         f"{t['total']:.1f} s (masks {t['masks']:.1f} s, RGB {t['rgb']:.1f} s, truth {t['truth']:.1f} s)")
    if cfg.check:
        summary["iou"] = _check(cfg.out)
    return summary


def _check(out: Path) -> dict[str, float]:
    from studio.console import info, warn
    from studio.synth.consistency import reprojection_iou

    worst = {name: float(v.min()) for name, v in reprojection_iou(out).items()}
    info("re-projection IoU (worst frame) per camera: "
         + ", ".join(f"{n} {v:.4f}" for n, v in worst.items()))
    if min(worst.values()) < 0.99:
        warn(f"re-projection IoU below 0.99 (worst {min(worst.values()):.4f})")
    return worst


COMMANDS = [
    Command(("synth", "sequence"), SynthSequenceConfig, run_sequence,
            help="render a calibrated synthetic studio sequence (masks, RGB, calib.json, truth) of an animated character"),
]
