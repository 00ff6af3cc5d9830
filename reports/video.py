"""MP4 videos that a browser plays (H.264, yuv420p) and the labelled frames that go into them.

- :func:`write_video`: RGB frames -> an H.264 MP4 (yuv420p, ``+faststart``) with the bundled
  ffmpeg of imageio-ffmpeg, written atomically (a temporary file beside it, then renamed).
  yuv420p needs an even width and height, so an odd frame is padded with black on the
  right / bottom (never resized).
- :func:`panel_strip`: panels side by side, each with a label bar on top, and an optional
  text (e.g. the frame number) in the bottom-left corner of the strip.
- :func:`error_overlay` (from :mod:`reports.overlay`): a prediction over its reference,
  white both, red missed, cyan spurious, black neither.
- :func:`video_frame_count` and :func:`video_info`: read a video back.
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterable

import numpy as np

from calib.fileio import atomic_path

CODEC = "libx264"
PIX_FMT = "yuv420p"


def as_rgb(image) -> np.ndarray:
    """(H, W) or (H, W, 1|3|4) bool, float in [0, 1] or uint8 -> (H, W, 3) uint8 RGB."""
    a = np.asarray(image)
    if a.dtype == bool:
        a = a.astype(np.uint8) * 255
    elif a.dtype != np.uint8:
        a = (np.clip(np.nan_to_num(a.astype(np.float64)), 0.0, 1.0) * 255 + 0.5).astype(np.uint8)
    if a.ndim == 2:
        a = a[..., None]
    if a.ndim != 3 or a.shape[2] not in (1, 3, 4):
        raise ValueError(f"an image must be (H, W) or (H, W, 1|3|4), got shape {np.shape(image)}")
    if a.shape[2] == 1:
        a = np.repeat(a, 3, axis=2)
    return np.ascontiguousarray(a[..., :3])


def pad_even(frame: np.ndarray) -> np.ndarray:
    """Pad (H, W, 3) with black on the right / bottom to an even width and height."""
    h, w = frame.shape[:2]
    if h % 2 == 0 and w % 2 == 0:
        return frame
    return np.pad(frame, ((0, h % 2), (0, w % 2), (0, 0)))


def write_video(path, frames: Iterable, fps: float = 12.0, crf: int = 20, progress=None) -> Path:
    """Write ``frames`` (each as :func:`as_rgb` accepts, all the same size) to ``path`` as H.264 yuv420p MP4.

    Atomic: nothing appears at ``path`` unless every frame was written. Odd sizes are
    padded to even (:func:`pad_even`). ``progress``: optional callable ``progress(i)``,
    called after frame ``i`` (0-based). Returns ``path``; raises ValueError on no frames or
    frames of different sizes.
    """
    import imageio_ffmpeg

    path = Path(path)
    it = iter(frames)
    try:
        first = pad_even(as_rgb(next(it)))
    except StopIteration:
        raise ValueError(f"{path}: no frames to write") from None
    h, w = first.shape[:2]
    with atomic_path(path, force=True) as tmp:
        writer = imageio_ffmpeg.write_frames(
            str(tmp), (w, h), fps=float(fps), codec=CODEC, pix_fmt_in="rgb24", pix_fmt_out=PIX_FMT,
            quality=None, macro_block_size=2, ffmpeg_log_level="error",
            output_params=["-crf", str(int(crf)), "-movflags", "+faststart"])
        writer.send(None)  # start ffmpeg
        try:
            frame, i = first, 0
            while True:
                if frame.shape[:2] != (h, w):
                    raise ValueError(f"{path}: frame {i} is {frame.shape[1]}x{frame.shape[0]} "
                                     f"(after padding), the first is {w}x{h}")
                writer.send(np.ascontiguousarray(frame))
                if progress is not None:
                    progress(i)
                try:
                    frame, i = pad_even(as_rgb(next(it))), i + 1
                except StopIteration:
                    break
        finally:
            writer.close()
    return path


def video_info(path) -> dict:
    """What ffmpeg reads from a video's header: ``codec``, ``pix_fmt``, ``size`` (w, h), ``fps``, ``duration``."""
    import imageio_ffmpeg

    gen = imageio_ffmpeg.read_frames(str(path))
    try:
        meta = next(gen)
    finally:
        gen.close()
    return meta


def video_frame_count(path) -> int:
    """The number of frames in the video at ``path`` (ffmpeg decodes it to count)."""
    import imageio_ffmpeg

    return int(imageio_ffmpeg.count_frames_and_secs(str(path))[0])


def _fit_scale(text: str, width: int, height: int, font, thickness: int) -> float:
    """The largest font scale, up to one for ``height``, at which ``text`` fits in ``width`` pixels."""
    import cv2

    scale = max(0.3, height / 420.0)
    tw = cv2.getTextSize(text, font, scale, thickness)[0][0] if text else 0
    if tw > width - 4 and tw > 0:
        scale *= (width - 4) / tw
    return max(scale, 0.2)


def panel_strip(panels, labels=None, texts=None, corner: str | None = None, height: int | None = None,
                gap: int = 2) -> np.ndarray:
    """Panels side by side in one (H', W', 3) uint8 RGB frame, each under a label bar.

    panels: images as :func:`as_rgb` accepts; each is resized (nearest neighbour, keeping its
    aspect) to ``height`` (default: the tallest panel). labels: one string per panel (e.g.
    "hull"), drawn in the bar on top; texts: optional second string per panel (e.g.
    "IoU 0.91"; None or "" for none), drawn after the label ("hull  IoU 0.91"). corner:
    optional text (e.g. "frame 12") drawn in the strip's bottom-left corner. Panels are
    separated by ``gap`` grey pixels.
    """
    import cv2

    panels = [as_rgb(p) for p in panels]
    if not panels:
        raise ValueError("panel_strip needs at least one panel")
    n = len(panels)
    labels = list(labels) if labels is not None else [""] * n
    texts = list(texts) if texts is not None else [""] * n
    if len(labels) != n or len(texts) != n:
        raise ValueError(f"{n} panels, {len(labels)} labels, {len(texts)} texts")
    H = int(height or max(p.shape[0] for p in panels))
    font, thick = cv2.FONT_HERSHEY_SIMPLEX, 1
    bar = max(12, int(round(H * 0.12)))
    cols = []
    for p, label, text in zip(panels, labels, texts):
        w = max(1, int(round(p.shape[1] * H / p.shape[0])))
        img = cv2.resize(p, (w, H), interpolation=cv2.INTER_NEAREST) if p.shape[:2] != (H, w) else p
        head = np.full((bar, w, 3), 32, np.uint8)
        caption = "  ".join(s for s in (str(label or ""), str(text or "")) if s)
        if caption:
            scale = _fit_scale(caption, w, bar * 3, font, thick)
            th = cv2.getTextSize(caption, font, scale, thick)[0][1]
            cv2.putText(head, caption, (2, (bar + th) // 2), font, scale, (255, 255, 255), thick, cv2.LINE_AA)
        cols.append(np.concatenate([head, img], 0))
    sep = np.full((H + bar, gap, 3), 128, np.uint8)
    parts = []
    for i, c in enumerate(cols):
        if i and gap:
            parts.append(sep)
        parts.append(c)
    strip = np.ascontiguousarray(np.concatenate(parts, 1))
    if corner:
        scale = _fit_scale(corner, strip.shape[1] // 2, bar * 3, font, thick)
        (tw, th), base = cv2.getTextSize(corner, font, scale, thick)
        y = strip.shape[0] - 3
        cv2.rectangle(strip, (0, y - th - 3), (tw + 4, strip.shape[0] - 1), (0, 0, 0), -1)
        cv2.putText(strip, corner, (2, y), font, scale, (255, 255, 0), thick, cv2.LINE_AA)
    return strip
