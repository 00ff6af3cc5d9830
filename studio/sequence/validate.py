"""Open-time checks of a sequence folder: which cameras, which frames, which sizes.

Everything here reads file listings and headers only, never pixels, so it stays
fast on long sequences; binary and empty masks are checked lazily on load
(:mod:`studio.sequence.loader`). Every problem is a one-line InputError.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from calib.errors import InputError
from calib.io import Rig
from studio import console
from studio.sequence.folder import FrameFolder
from studio.sequence.video import VIDEO_SUFFIXES, VideoFrames

MASK_SUFFIXES = (".png",)
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")
RESERVED = {"truth"}


@dataclass
class CameraSource:
    """Where one camera's frames live: masks (required) and RGB images (optional)."""

    name: str
    folder: Path
    masks: FrameFolder | VideoFrames
    images: FrameFolder | VideoFrames | None


def _media(folder: Path, stem: str, suffixes: tuple[str, ...]):
    """``folder/stem/`` (frame files, preferred) or ``folder/stem.mp4`` (video), or None."""
    if (folder / stem).is_dir():
        return FrameFolder(folder / stem, suffixes)
    for suffix in VIDEO_SUFFIXES:
        if (folder / f"{stem}{suffix}").is_file():
            return VideoFrames(folder / f"{stem}{suffix}")
    return None


def _has_media(folder: Path) -> bool:
    return any((folder / s).is_dir() or any((folder / f"{s}{v}").is_file() for v in VIDEO_SUFFIXES)
               for s in ("masks", "images"))


def find_camera_folders(seq_dir: Path) -> dict[str, Path]:
    """name -> folder for every sub-folder of ``seq_dir`` holding masks or images."""
    if not seq_dir.is_dir():
        raise InputError(f"{seq_dir}: no such sequence folder")
    folders = {p.name: p for p in sorted(seq_dir.iterdir())
               if p.is_dir() and not p.name.startswith(".") and p.name not in RESERVED and _has_media(p)}
    if not folders:
        raise InputError(f"{seq_dir}: no camera folders (expected <camera>/masks/000000.png or "
                         "<camera>/masks.mp4)")
    return folders


def camera_source(name: str, folder: Path) -> CameraSource:
    masks = _media(folder, "masks", MASK_SUFFIXES)
    if masks is None:
        raise InputError(f"{folder}: camera {name!r} has no masks (expected masks/000000.png or masks.mp4)")
    return CameraSource(name, folder, masks, _media(folder, "images", IMAGE_SUFFIXES))


def choose_cameras(folders: dict[str, Path], rig: Rig, calib_path, selected=None, listed=None) -> list[str]:
    """The cameras to use, in calibration order.

    Without ``selected``: every camera folder, each of which must be calibrated;
    calibrated cameras without a folder are reported and ignored. With ``selected``
    (explicit names): each must be both calibrated and present. ``listed`` (from
    sequence.json) names cameras that must have a folder.
    """
    for name in listed or []:
        if name not in folders:
            raise InputError(f"sequence.json lists camera {name!r} but there is no {name}/ folder with masks")
    if selected:
        for name in selected:
            if name not in rig.cameras:
                raise InputError(f"camera {name!r} is not in {calib_path} (it has {', '.join(rig.names)})")
            if name not in folders:
                raise InputError(f"camera {name!r} has no folder with masks in the sequence")
        return [n for n in rig.names if n in set(selected)]
    for name, folder in folders.items():
        if name not in rig.cameras:
            raise InputError(f"{folder}: camera folder {name!r} has no calibration in {calib_path} "
                             f"(calibrated: {', '.join(rig.names)})")
    unused = [n for n in rig.names if n not in folders]
    if unused:
        console.warn(f"calibrated cameras without a folder in the sequence, ignored: {', '.join(unused)}")
    return [n for n in rig.names if n in folders]


def check_frames(sources: list[CameraSource], n_frames: int | None = None) -> list[int]:
    """The sequence's frames: every frame any camera has; none may be missing, and n_frames must match."""
    expected: set[int] = set()
    for src in sources:
        expected.update(src.masks.frames)
    frames = sorted(expected)
    for src in sources:
        for kind, media in (("mask", src.masks), ("image", src.images)):
            if media is None:
                continue
            missing = sorted(expected.difference(media.frames))
            if missing:
                raise InputError(f"{media.path}: camera {src.name!r} is missing frame {missing[0]:06d} "
                                 f"({len(missing)} of {len(frames)} {kind} frames missing)")
    if n_frames is not None and n_frames != len(frames):
        raise InputError(f"sequence.json says n_frames is {n_frames} but the cameras have {len(frames)} "
                         f"frames ({frames[0]:06d}-{frames[-1]:06d})")
    return frames


def check_sizes(sources: list[CameraSource], rig: Rig, calib_path) -> None:
    """Every mask and image file (by header) has its camera's calibrated image_size."""
    for src in sources:
        size = rig[src.name].image_size
        for media in (src.masks, src.images):
            if media is not None:
                media.check_size(size, src.name, calib_path)
