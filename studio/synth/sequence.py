"""Write a synthetic calibrated studio sequence (the sequence folder format of the README).

A character is filmed by a ring of cameras (:mod:`studio.synth.ring`). Per frame:
exact masks for every camera (:func:`recon.raster.rasterize_silhouette` of the posed
mesh), Cycles RGB for a few chosen cameras (:mod:`studio.synth.rgb`), and the truth:
the posed mesh as PLY and the subject's floor contact point g and height h. A posed character
(:class:`~studio.synth.posed.PosedCharacter`) records its pose in both sequence.json and
truth/subject.json (``"pose": {"bend_deg": B, "arms_deg": A}``).

Truth definitions (world frame, floor plane from calib.json, up = its normal):

- h: the posed mesh's extent along up above the floor, ``max(up . v) - floor offset``;
- g: the floor contact point, the area centroid of the footprint of the body's part within
  ``CONTACT_TOL`` (5 cm) of its lowest point, on the floor. :mod:`recon.subject` defines
  it (and says why) and measures the hull's g the same way.

The whole folder is written into a temporary sibling and renamed into place at the
end, so an interrupted run never leaves a half sequence at OUT.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from calib.errors import InputError
from calib.fileio import check_writable, replace_folder, write_image_atomic, write_json_atomic
from calib.io import Rig, save_calib
from calib.plane import Plane
from recon.mesh import Mesh, write_ply
from recon.raster import rasterize_silhouette
from recon.subject import CONTACT_TOL, mesh_root
from studio.cliargs import parse_size
from studio.console import info, progress, warn
from studio.synth.characters import make_character
from studio.synth.consistency import reprojection_iou
from studio.synth.posed import PoseOffset
from studio.synth.rgb import RgbRenderer
from studio.synth.ring import RingSpec, ring_rig

FRAMING_FRAMES = 64  # frames sampled to frame the cameras on the subject


@dataclass(frozen=True)
class SequenceSpec:
    """What to write.

    Attributes:
        frames: number of frames (the motion loops if it is shorter).
        ring: the camera ring.
        seed: the camera ring's seed (and Cycles').
        rgb_cameras: names of the cameras that get RGB frames (empty: none).
        samples: Cycles samples per pixel for the RGB frames.
    """

    frames: int = 30
    ring: RingSpec = field(default_factory=RingSpec)
    seed: int = 0
    rgb_cameras: tuple[str, ...] = ("cam00",)
    samples: int = 8


def frame_name(i: int, suffix: str = ".png") -> str:
    """The file name of frame ``i``: six zero-padded digits."""
    return f"{i:06d}{suffix}"


def subject_truth(vertices, faces, floor: Plane) -> tuple[np.ndarray, float]:
    """(V, 3) world posed vertices, (F, 3) faces -> (g (3,) world on the floor, h metres); see the module docstring."""
    return mesh_root(vertices, faces, floor)


def prepare_output(out: Path, force: bool) -> Path:
    """Check OUT may be written; return a fresh temporary folder beside it for the new sequence."""
    out = Path(out)
    check_writable(out, force)
    if out.exists() and not out.is_dir():
        raise InputError(f"{out}: exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not any((out / n).exists() for n in ("sequence.json", "calib.json")):
        raise InputError(f"{out}: a non-empty folder that is not a sequence; not replacing it even with --force")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
    os.chmod(tmp, 0o755)  # mkdtemp makes it private; the sequence is an ordinary folder
    return tmp


def framing_points(character, frames: int) -> np.ndarray:
    """(P, 3) world: the character's vertices over (up to FRAMING_FRAMES of) the sequence's frames."""
    idx = np.unique(np.linspace(0, frames - 1, min(frames, FRAMING_FRAMES)).round().astype(int))
    return np.concatenate([character.vertices(int(i) % character.n_frames) for i in idx])


def synthesize_sequence(out, character: str = "CesiumMan", motion: str | None = None, frames: int = 30,
                        cameras: int = 8, image_size: tuple[int, int] = (640, 480), seed: int = 0,
                        layout: str = "staggered", rgb_cameras: tuple[str, ...] = ("cam00",), samples: int = 8,
                        force: bool = False, height: float | None = None,
                        pose: str | PoseOffset | None = None) -> dict:
    """Write the named ``character`` (:func:`studio.synth.characters.make_character`: CesiumMan,
    RobotExpressive, makehuman:<body>, a .glb; ``height`` metres tall, or its own) playing ``motion``
    (with ``pose`` on top, e.g. ``"bend=60,arms=120"``; makehuman only) to ``out``, filmed by a ring of
    ``cameras`` (:class:`~studio.synth.ring.RingSpec` defaults otherwise); :func:`write_sequence`'s summary.
    """
    ring = RingSpec(n=cameras, image_size=tuple(image_size), layout=layout)
    spec = SequenceSpec(frames=frames, ring=ring, seed=seed, rgb_cameras=tuple(rgb_cameras), samples=samples)
    check_writable(out, force)  # fail before the slow set-up
    return write_sequence(out, make_character(character, motion, height=height, pose=pose), spec, force=force)


def write_sequence(out, character, spec: SequenceSpec = SequenceSpec(), force: bool = False) -> dict:
    """Write ``character`` filmed as ``spec`` says to the sequence folder ``out``.

    Returns a summary: ``{"out", "frames", "cameras", "rgb_cameras", "timings_s": {...}}``.
    """
    out = Path(out)
    if spec.frames < 1:
        raise InputError(f"frames must be at least 1, got {spec.frames}")
    tmp = prepare_output(out, force)
    try:
        summary = _write_all(tmp, character, spec)
        replace_folder(tmp, out)  # the finished sequence replaces an old one there
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    summary["out"] = str(out)
    return summary


def _write_all(root: Path, character, spec: SequenceSpec) -> dict:
    t0 = time.perf_counter()
    rig = ring_rig(spec.ring, framing_points(character, spec.frames), spec.seed)
    missing = [n for n in spec.rgb_cameras if n not in rig.cameras]
    if missing:
        raise InputError(f"--rgb-cameras: no camera {', '.join(missing)} (the ring has {rig.names[0]}..{rig.names[-1]})")
    save_calib(rig, root / "calib.json")
    if spec.frames > character.n_frames:
        info(f"{character.name}/{character.motion} has {character.n_frames} frames; looping it for {spec.frames}")
    renderer = None
    if spec.rgb_cameras:
        renderer = RgbRenderer(character, [rig[n] for n in spec.rgb_cameras], samples=spec.samples,
                               floor=rig.floor_or_default(), seed=spec.seed)
    timings = {"setup": time.perf_counter() - t0, "masks": 0.0, "rgb": 0.0, "truth": 0.0}
    subjects = _frame_loop(root, character, rig, renderer, spec.frames, timings)
    _write_metadata(root, character, rig, spec, subjects, timings)
    timings["total"] = time.perf_counter() - t0
    return {"frames": spec.frames, "cameras": rig.names, "rgb_cameras": list(spec.rgb_cameras),
            "timings_s": {k: round(v, 3) for k, v in timings.items()}}


def _frame_loop(root: Path, character, rig: Rig, renderer, frames: int, timings: dict) -> list[dict]:
    floor = rig.floor_or_default()
    subjects, empty = [], {}
    for i in progress(range(frames), total=frames, description=f"synth {character.name}"):
        cf = i % character.n_frames
        t = time.perf_counter()
        verts = renderer.pose(cf) if renderer else character.vertices(cf)
        for name, cam in rig.cameras.items():
            mask = rasterize_silhouette(verts, character.faces, cam)
            if not mask.any():
                empty.setdefault(name, []).append(i)
            write_image_atomic(root / name / "masks" / frame_name(i), mask.astype(np.uint8) * 255)
        timings["masks"] += time.perf_counter() - t
        if renderer:
            t = time.perf_counter()
            for name, rgb in renderer.render().items():
                write_image_atomic(root / name / "images" / frame_name(i), rgb)
            timings["rgb"] += time.perf_counter() - t
        t = time.perf_counter()
        write_ply(root / "truth" / "meshes" / frame_name(i, ".ply"), Mesh(verts, character.faces))
        g, h = subject_truth(verts, character.faces, floor)
        subjects.append({"frame": i, "g": [round(float(x), 6) for x in g], "h": round(h, 6)})
        timings["truth"] += time.perf_counter() - t
    _warn_empty(empty)
    return subjects


def _warn_empty(empty: dict[str, list[int]]) -> None:
    """One line for the cameras that lost the subject: camera -> the frames where its mask is empty."""
    if empty:
        worst = max(empty, key=lambda n: len(empty[n]))
        frames = empty[worst]
        warn(f"the subject leaves the image of {len(empty)} camera(s), whose masks are empty there (worst: "
             f"{worst}, {len(frames)} frame(s) from {frames[0]} to {frames[-1]}); studio process skips those "
             "frames: widen the ring (--radius) or shorten the motion (--frames)")


def _pose_metadata(character) -> dict:
    """``{"pose": {"bend_deg": B, "arms_deg": A}}`` for a posed character, else ``{}``."""
    pose = getattr(character, "pose", None)
    return {"pose": pose.as_dict()} if isinstance(pose, PoseOffset) else {}


def _write_metadata(root: Path, character, rig: Rig, spec: SequenceSpec, subjects, timings) -> None:
    pose = _pose_metadata(character)
    write_json_atomic(root / "truth" / "subject.json", {
        "character": character.name, "motion": character.motion, **pose,
        "g_definition": f"area centroid of the footprint of the body within {CONTACT_TOL} m of its lowest point, on the floor",
        "h_definition": "extent of the posed mesh along up above the floor",
        "frames": subjects})
    write_json_atomic(root / "sequence.json", {
        "fps": character.fps, "n_frames": spec.frames, "cameras": rig.names,
        "character": character.name, "motion": character.motion, **pose, "seed": spec.seed,
        "image_size": list(spec.ring.image_size), "rgb_cameras": list(spec.rgb_cameras),
        "samples": spec.samples, "generator": "studio synth sequence",
        "timings_s": {k: round(v, 3) for k, v in timings.items()}})


def _range(values, name: str) -> tuple[float, float]:
    if len(values) != 2:
        raise InputError(f"--{name}: expected MIN MAX, got {len(values)} values")
    return float(values[0]), float(values[1])


def sequence_spec(cfg) -> SequenceSpec:
    """The :class:`SequenceSpec` that a ``studio synth sequence`` config asks for (any object with
    its fields: cameras, radius, camera_height, layout, size, distortion, frames, seed, rgb_cameras, samples)."""
    rgb = () if [c.lower() for c in cfg.rgb_cameras] == ["none"] else tuple(cfg.rgb_cameras)
    if cfg.samples < 1:
        raise InputError(f"--samples must be at least 1, got {cfg.samples}")
    ring = RingSpec(n=cfg.cameras, radius=_range(cfg.radius, "radius"),
                    height=_range(cfg.camera_height, "camera-height"),
                    layout=cfg.layout, image_size=parse_size(cfg.size), distortion=cfg.distortion)
    return SequenceSpec(frames=cfg.frames, ring=ring, seed=cfg.seed, rgb_cameras=rgb, samples=cfg.samples)


def run_synth_sequence(cfg) -> dict:
    """``studio synth sequence``: write the sequence ``cfg`` asks for (its fields as :func:`sequence_spec`, and
    out, character, motion, height, pose (absent: none), check, force), print a summary; :func:`write_sequence`'s
    summary, with ``"iou"`` (:func:`check_reprojection`) when ``cfg.check``."""
    spec = sequence_spec(cfg)
    check_writable(cfg.out, cfg.force)  # fail before the slow set-up
    character = make_character(cfg.character, cfg.motion, height=cfg.height, pose=getattr(cfg, "pose", None))
    summary = write_sequence(cfg.out, character, spec, force=cfg.force)
    t = summary["timings_s"]
    info(f"wrote {cfg.out}: {spec.frames} frames x {len(summary['cameras'])} cameras "
         f"{spec.ring.image_size[0]}x{spec.ring.image_size[1]}, RGB for {', '.join(spec.rgb_cameras) or 'none'}; "
         f"{t['total']:.1f} s (masks {t['masks']:.1f} s, RGB {t['rgb']:.1f} s, truth {t['truth']:.1f} s)")
    if cfg.check:
        summary["iou"] = check_reprojection(cfg.out)
    return summary


def check_reprojection(out: Path) -> dict[str, float]:
    """Re-project the truth meshes of the sequence at ``out``: the worst frame's mask IoU per camera (printed,
    with a warning below 0.99)."""
    worst = {name: float(v.min()) for name, v in reprojection_iou(out).items()}
    info("re-projection IoU (worst frame) per camera: "
         + ", ".join(f"{n} {v:.4f}" for n, v in worst.items()))
    if min(worst.values()) < 0.99:
        warn(f"re-projection IoU below 0.99 (worst {min(worst.values()):.4f})")
    return worst
