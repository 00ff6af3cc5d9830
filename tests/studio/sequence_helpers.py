"""Tiny sequence folders for the sequence tests: 32x24 masks of discs, a few cameras and frames."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from calib.camera import Camera
from calib.io import Rig, save_calib
from calib.plane import Plane

SIZE = (32, 24)
CAMS = ("cam00", "cam01", "cam02")


def disc_mask(cam_index: int, frame: int, size=SIZE) -> np.ndarray:
    """(H, W) uint8 0/255: a disc that moves with the frame and differs per camera."""
    w, h = size
    img = np.zeros((h, w), np.uint8)
    cv2.circle(img, (8 + 4 * frame, 8 + 3 * cam_index), 5, 255, -1)
    return img


def rgb_frame(cam_index: int, frame: int, size=SIZE) -> np.ndarray:
    """(H, W, 3) uint8 RGB: a distinct colour per camera and frame, red disc on top."""
    w, h = size
    img = np.full((h, w, 3), (10 * cam_index, 20 * frame, 200), np.uint8)
    img[disc_mask(cam_index, frame, size) > 0] = (255, 0, 0)
    return img


def write_calib(path: Path, cams=CAMS, size=SIZE) -> Rig:
    cameras = {}
    for i, name in enumerate(cams):
        a = 2 * np.pi * i / len(cams)
        cameras[name] = Camera.look_at([4 * np.cos(a), 4 * np.sin(a), 2.0], [0, 0, 1],
                                       image_size=size, name=name)
    rig = Rig(cameras)
    save_calib(rig, path, force=True)
    return rig


def write_png(path: Path, img: np.ndarray) -> None:
    """Write (H, W) or (H, W, 3) RGB uint8 ``img`` as a PNG."""
    path.parent.mkdir(parents=True, exist_ok=True)
    assert cv2.imwrite(str(path), img[:, :, ::-1] if img.ndim == 3 else img)


def make_sequence(root: Path, cams=CAMS, n_frames: int = 3, images: bool = True,
                  meta: dict | None = None, truth: bool = False) -> Path:
    """A good sequence folder: calib.json, masks (and images) per camera, optional truth/."""
    write_calib(root / "calib.json", cams)
    for i, cam in enumerate(cams):
        for f in range(n_frames):
            write_png(root / cam / "masks" / f"{f:06d}.png", disc_mask(i, f))
            if images:
                write_png(root / cam / "images" / f"{f:06d}.png", rgb_frame(i, f))
    if meta is not None:
        (root / "sequence.json").write_text(json.dumps(meta))
    if truth:
        write_truth(root / "truth", n_frames)
    return root


def write_truth(folder: Path, n_frames: int) -> None:
    import trimesh

    frames = []
    for f in range(n_frames):
        mesh = trimesh.creation.box(extents=(0.4, 0.3, 1.7))
        mesh.apply_translation((0.1 * f, 0, 0.85))
        (folder / "meshes").mkdir(parents=True, exist_ok=True)
        mesh.export(folder / "meshes" / f"{f:06d}.ply")
        frames.append({"frame": f, "g": [0.1 * f, 0.0, 0.0], "h": 1.7})
    subject = {"frames": frames, "character": "box", "motion": "slide"}
    (folder / "subject.json").write_text(json.dumps(subject))


def write_video(path: Path, frames: list[np.ndarray], fps: float = 25.0) -> None:
    """Write (H, W[, 3]) uint8 RGB frames as an mp4 (OpenCV's mp4v codec)."""
    h, w = frames[0].shape[:2]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
    for img in frames:
        writer.write(cv2.cvtColor(img, cv2.COLOR_GRAY2BGR) if img.ndim == 2 else img[:, :, ::-1].copy())
    writer.release()


class WarnRecorder:
    """Stands in for ``studio.console.warn`` and keeps the messages."""

    def __init__(self):
        self.messages: list[str] = []

    def __call__(self, message: str) -> None:
        self.messages.append(message)


def write_mask_sequence(root: Path, cams: list[Camera], meshes, floor: bool = True, blank=()) -> Path:
    """calib.json of ``cams`` (floor z = 0 unless ``floor`` is False) and, per camera and frame f, the
    silhouette of ``meshes[f]`` ((V, 3) world vertices, (F, 3) faces) as its mask; the masks of the
    (camera name, frame) pairs in ``blank`` are all black."""
    from recon.raster import rasterize_silhouette

    save_calib(Rig({c.name: c for c in cams}, Plane.floor() if floor else None), root / "calib.json", force=True)
    for f, (v, faces) in enumerate(meshes):
        for c in cams:
            m = rasterize_silhouette(v, faces, c).astype(np.uint8) * 255
            if (c.name, f) in blank:
                m[:] = 0
            (root / c.name / "masks").mkdir(parents=True, exist_ok=True)
            cv2.imwrite(str(root / c.name / "masks" / f"{f:06d}.png"), m)
    return root
