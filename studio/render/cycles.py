"""Cycles settings and rendering a bpy scene into a numpy array.

Only Cycles works headless (Eevee and Workbench need a display). Renders are read back
through a float OpenEXR file, so the arrays are linear scene-referred radiance.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np

from studio.interrupts import native_call
from studio.render.bpyutil import quiet_stdout


def configure_cycles(scene, samples: int, denoise: bool, seed: int = 0, threads: int = 0,
                     max_bounces: int = 4) -> None:
    """Cycles on the CPU with ``samples`` per pixel, a fixed ``seed`` and a plain view transform.

    ``threads`` = 0 lets Cycles use every core. Bounces are kept low: the scene is
    diffuse and the shadows (not the interreflections) are what matters.
    """
    scene.render.engine = "CYCLES"
    c = scene.cycles
    c.device = "CPU"
    c.samples = int(samples)
    c.use_adaptive_sampling = False
    c.use_denoising = bool(denoise)
    if denoise:
        c.denoiser = "OPENIMAGEDENOISE"
    c.seed = int(seed)
    c.use_animated_seed = False
    c.max_bounces = max_bounces
    c.diffuse_bounces = min(max_bounces, 2)
    c.glossy_bounces = 0
    c.transmission_bounces = 0
    c.volume_bounces = 0
    c.transparent_max_bounces = 8
    c.sample_clamp_indirect = 10.0
    c.caustics_reflective = False
    c.caustics_refractive = False
    c.blur_glossy = 1.0
    c.pixel_filter_type = "BOX"
    c.filter_width = 1.0
    scene.render.film_transparent = False
    scene.render.threads_mode = "FIXED" if threads else "AUTO"
    if threads:
        scene.render.threads = threads
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    # no persistent data: with it, Cycles keeps rendering a gobo's first texture after its pixels
    # change (tests/studio/test_render_fast.py); it saved nothing measurable (docs/render/README.md)
    scene.render.use_persistent_data = False


def render_array(scene, path: Path | None = None) -> np.ndarray:
    """Render ``scene`` now; (H, W, 4) float32 linear RGBA, row 0 at the top.

    The render goes through an OpenEXR file (``path`` if given, else a temporary one).
    """
    import bpy

    r = scene.render
    r.image_settings.file_format = "OPEN_EXR"
    r.image_settings.color_depth = "32"
    r.image_settings.color_mode = "RGBA"
    tmp = None
    if path is None:
        fd, tmp = tempfile.mkstemp(suffix=".exr", prefix="studio_render_")
        os.close(fd)
        path = Path(tmp)
    try:
        r.filepath = str(path)
        # native_call: Ctrl-C or SIGTERM end the run during the render (studio.interrupts)
        with quiet_stdout(), native_call(*([tmp] if tmp else [])):  # quiet: a 'Saved: ...' line per render
            bpy.ops.render.render(write_still=True, scene=scene.name)
        return read_exr(path)
    finally:
        if tmp is not None and os.path.exists(tmp):
            os.remove(tmp)


def read_exr(path) -> np.ndarray:
    """(H, W, 4) float32 linear RGBA from an OpenEXR file, row 0 at the top (via bpy)."""
    import bpy

    img = bpy.data.images.load(str(path), check_existing=False)
    try:
        w, h = img.size
        buf = np.empty(w * h * 4, np.float32)
        img.pixels.foreach_get(buf)
    finally:
        bpy.data.images.remove(img)
    return buf.reshape(h, w, 4)[::-1].copy()


def timed_render(scene, path: Path | None = None) -> tuple[np.ndarray, float]:
    """:func:`render_array` and its wall time in seconds."""
    t0 = time.perf_counter()
    img = render_array(scene, path)
    return img, time.perf_counter() - t0


def to_srgb8(linear) -> np.ndarray:
    """(H, W, C) float linear -> (H, W, C) uint8 sRGB (display only; alpha kept linear)."""
    x = np.clip(np.asarray(linear, np.float32), 0.0, 1.0)
    rgb = x[..., :3]
    srgb = np.where(rgb <= 0.0031308, 12.92 * rgb, 1.055 * np.power(rgb, 1 / 2.4) - 0.055)
    out = np.concatenate([srgb, x[..., 3:]], axis=-1) if x.shape[-1] > 3 else srgb
    return np.round(out * 255).astype(np.uint8)
