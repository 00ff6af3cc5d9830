"""Open a sequence folder (see docs/sequence_format.md) and load its frames lazily.

``open_sequence`` validates the layout at once (cameras, frame lists, sizes from
file headers); pixels are decoded only when asked for. Non-binary masks are
thresholded at 127 with one warning per sequence; a frame with an empty mask in
any selected camera is reported and left out of :attr:`Sequence.valid_frames`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from calib.camera import Camera
from calib.errors import InputError
from calib.io import Rig, load_calib
from studio import console
from studio.sequence.imagefile import size_mismatch
from studio.sequence.masks import to_mask
from studio.sequence.metadata import read_metadata
from studio.sequence.truth import FOLDER as TRUTH_FOLDER, Truth
from studio.sequence.validate import (CameraSource, camera_source, check_frames, check_sizes,
                                      choose_cameras, find_camera_folders)
from studio.sequence.video import VideoFrames

DEFAULT_FPS = 30.0
_MAX_LISTED = 10


@dataclass
class _LoadState:
    """What a sequence and its camera selections learn while loading: shared between them."""

    warned_nonbinary: bool = False
    empty: dict[tuple[str, int], bool] = field(default_factory=dict)
    reported: set[int] = field(default_factory=set)


class Sequence:
    """A calibrated multi-camera sequence of masks (and optional RGB), loaded lazily.

    Attributes:
        root: the sequence folder.
        rig: the calibration of the selected cameras (calib.json order).
        calib_path: where the calibration came from.
        frames: every frame index of the sequence, sorted.
        meta: the contents of sequence.json ({} without one).
        truth: :class:`Truth` for synthetic sequences with a ``truth/`` folder, else None.
    """

    def __init__(self, root: Path, rig: Rig, calib_path: Path, sources: dict[str, CameraSource],
                 frames: list[int], meta: dict, truth: Truth | None, state: _LoadState | None = None,
                 mask_filter=None):
        self.root, self.rig, self.calib_path = root, rig, calib_path
        self._sources, self.frames, self.meta, self.truth = sources, frames, meta, truth
        self._frame_set = frozenset(frames)
        self._state = state or _LoadState()
        self._mask_filter = mask_filter

    @property
    def names(self) -> list[str]:
        """The selected camera names, in calib.json order."""
        return self.rig.names

    @property
    def fps(self) -> float:
        """Frame rate: sequence.json's, else the first video's, else 30."""
        if self.meta.get("fps"):
            return float(self.meta["fps"])
        for src in self._sources.values():
            for media in (src.masks, src.images):
                if media is not None and media.fps:
                    return float(media.fps)
        return DEFAULT_FPS

    def camera(self, name: str) -> Camera:
        self._source(name)
        return self.rig[name]

    def select(self, names) -> "Sequence":
        """The same sequence restricted to the cameras ``names`` (e.g. the monocular view)."""
        names = [names] if isinstance(names, str) else list(names)
        for n in names:
            self._source(n)
        keep = [n for n in self.names if n in set(names)]
        return Sequence(self.root, self.rig.subset(keep), self.calib_path,
                        {n: self._sources[n] for n in keep}, self.frames, self.meta, self.truth, self._state,
                        self._mask_filter)

    def aligned(self, to_world) -> "Sequence":
        """The same sequence with its cameras (and truth) mapped by ``to_world``, a
        :class:`calib.similarity.Similarity` from the calibration's frame to the internal world."""
        rig = Rig({n: to_world.camera(c) for n, c in self.rig.cameras.items()},
                  None if self.rig.floor is None else to_world.plane(self.rig.floor),
                  to_world.directions(self.rig.up), "m")
        truth = None if self.truth is None else self.truth.aligned(to_world)
        return Sequence(self.root, rig, self.calib_path, self._sources, self.frames, self.meta, truth, self._state,
                        self._mask_filter)

    def perturbed(self, cameras: dict[str, Camera] | None = None, mask_filter=None) -> "Sequence":
        """The same sequence seen through other calibrations and altered masks (``studio stress``).

        cameras: name -> the :class:`Camera` that replaces the rig's (same frame as the rig);
        mask_filter: ``(name, frame, (H, W) bool) -> (H, W) bool``, applied to every decoded mask.
        The truth is kept as it is: the perturbed inputs are scored against the clean world.
        """
        rig = Rig({**self.rig.cameras, **(cameras or {})}, self.rig.floor, self.rig.up, self.rig.units)
        return Sequence(self.root, rig, self.calib_path, self._sources, self.frames, self.meta, self.truth,
                        _LoadState(), mask_filter)

    def has_images(self, name: str) -> bool:
        return self._source(name).images is not None

    def image_source(self, name: str) -> str | None:
        """How the camera's RGB frames are stored ("png", "jpg", "mp4", ...), or None."""
        images = self._source(name).images
        return None if images is None else images.kind

    def mask_source(self, name: str) -> str:
        return self._source(name).masks.kind

    def forks_safely(self, names) -> bool:
        """Whether a forked child can read these cameras' masks: not from videos, since OpenCV's
        video decoder hangs when opened in a child forked after the parent used one (measured)."""
        return not any(isinstance(self._source(n).masks, VideoFrames) for n in names)

    def mask(self, name: str, frame: int) -> np.ndarray:
        """(H, W) bool silhouette of camera ``name`` in ``frame`` (subject = True)."""
        src = self._source(name)
        raw = self._read(src.masks, name, frame, color=False)
        mask, thresholded = to_mask(raw, force_threshold=isinstance(src.masks, VideoFrames))
        if self._mask_filter is not None:
            mask = np.asarray(self._mask_filter(name, frame, mask), bool)
        if thresholded and not self._state.warned_nonbinary:
            self._state.warned_nonbinary = True
            console.warn(f"{src.masks.where(frame)}: mask is not binary; thresholding masks at 127 "
                         "(said once per sequence)")
        self._state.empty[(name, frame)] = not mask.any()
        return mask

    def masks(self, frame: int) -> dict[str, np.ndarray]:
        """camera name -> (H, W) bool silhouette in ``frame``, for every selected camera."""
        return {n: self.mask(n, frame) for n in self.names}

    def image(self, name: str, frame: int) -> np.ndarray | None:
        """(H, W, 3) uint8 RGB frame of camera ``name``, or None if it has no images."""
        src = self._source(name)
        if src.images is None:
            return None
        return self._read(src.images, name, frame, color=True)

    @property
    def empty(self) -> dict[int, list[str]]:
        """frame -> selected cameras whose mask is empty, for frames that have any (decodes all masks)."""
        todo = [(n, f) for f in self.frames for n in self.names if (n, f) not in self._state.empty]
        if todo:
            for n, f in console.progress(todo, total=len(todo), description="checking masks"):
                self.mask(n, f)
        found = self._empty_now()
        self._report(found)
        return found

    @property
    def valid_frames(self) -> list[int]:
        """Frames whose mask is non-empty in every selected camera (decodes all masks once)."""
        empty = self.empty
        return [f for f in self.frames if f not in empty]

    def iter_masks(self, description: str = "loading masks"):
        """Yield (frame, {camera: (H, W) bool}) for every valid frame, in one decoding pass.

        Frames with an empty mask in a selected camera are reported and skipped.
        """
        for frame in console.progress(self.frames, total=len(self.frames), description=description):
            masks = self.masks(frame)
            empty = [n for n, m in masks.items() if not m.any()]
            if empty:
                self._report({frame: empty})
                continue
            yield frame, masks

    def _empty_now(self) -> dict[int, list[str]]:
        return {f: cams for f in self.frames
                if (cams := [n for n in self.names if self._state.empty.get((n, f))])}

    def _report(self, empty: dict[int, list[str]]) -> None:
        new = {f: c for f, c in empty.items() if f not in self._state.reported}
        if not new:
            return
        self._state.reported.update(new)
        items = [f"{f:06d} ({', '.join(c)})" for f, c in list(new.items())[:_MAX_LISTED]]
        more = f", ... ({len(new) - _MAX_LISTED} more)" if len(new) > _MAX_LISTED else ""
        noun = "frame has" if len(new) == 1 else "frames have"
        console.warn(f"{len(new)} {noun} an empty mask, skipped: {', '.join(items)}{more}")

    def _source(self, name: str) -> CameraSource:
        try:
            return self._sources[name]
        except KeyError:
            raise InputError(f"camera {name!r} is not in the sequence {self.root} "
                             f"(it has {', '.join(self.names)})") from None

    def _read(self, media, name: str, frame: int, color: bool) -> np.ndarray:
        if frame not in self._frame_set:
            raise InputError(f"{self.root}: no frame {frame} (frames {self.frames[0]}-{self.frames[-1]})")
        raw = media.read(frame, color)
        expected = self.rig[name].image_size
        if raw.shape[1::-1] != tuple(expected):
            raise size_mismatch(media.where(frame), raw.shape[1::-1], name, expected, self.calib_path)
        return raw

    def __len__(self) -> int:
        return len(self.frames)

    def __repr__(self) -> str:
        return (f"Sequence({self.root}, cameras={self.names}, frames={len(self.frames)}, "
                f"truth={'yes' if self.truth else 'no'})")


def open_sequence(seq_dir, calib_path=None, cameras=None) -> Sequence:
    """Open and validate ``seq_dir``; one-line InputError on any problem.

    Args:
        seq_dir: the sequence folder.
        calib_path: calib.json (default ``seq_dir/calib.json``).
        cameras: camera names to use (default: every camera folder); named
            cameras must be calibrated and present.
    """
    root = Path(seq_dir)
    folders = find_camera_folders(root)
    calib_path = Path(calib_path) if calib_path is not None else root / "calib.json"
    if not calib_path.is_file():
        raise InputError(f"{calib_path}: no such calibration file (pass --cameras CALIB.json)")
    rig = load_calib(calib_path)
    meta = read_metadata(root)
    cameras = [cameras] if isinstance(cameras, str) else cameras
    names = choose_cameras(folders, rig, calib_path, cameras, meta.get("cameras"))
    sources = {n: camera_source(n, folders[n]) for n in names}
    frames = check_frames(list(sources.values()), meta.get("n_frames"))
    check_sizes(list(sources.values()), rig, calib_path)
    truth = Truth(root / TRUTH_FOLDER) if (root / TRUTH_FOLDER).is_dir() else None
    return Sequence(root, rig.subset(names), calib_path, sources, frames, meta, truth)
