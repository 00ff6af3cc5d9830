"""Quality presets: resolution, samples and denoising; every value overridable."""

from __future__ import annotations

from dataclasses import dataclass, replace

from calib.camera import Camera
from calib.errors import InputError


@dataclass(frozen=True)
class Quality:
    """Render quality: ``width`` in pixels (None = the camera's own), ``samples``, ``denoise``."""

    name: str
    width: int | None
    samples: int
    denoise: bool

    def render_camera(self, camera: Camera) -> Camera:
        """``camera`` scaled to this width (aspect and pixel-centre convention kept)."""
        if self.width is None or self.width == camera.width:
            return camera
        return camera.scaled(self.width / camera.width)


PRESETS = {
    "tiny": Quality("tiny", 64, 4, False),  # tests
    "preview": Quality("preview", 320, 16, True),
    "final": Quality("final", None, 128, True),
}


def quality(preset: str = "preview", width: int | None = None, samples: int | None = None,
            denoise: bool | None = None) -> Quality:
    """Preset ``preset`` with any of ``width``, ``samples``, ``denoise`` overridden."""
    if preset not in PRESETS:
        raise InputError(f"render: unknown preset {preset!r} (choose from {', '.join(PRESETS)})")
    q = PRESETS[preset]
    if width is not None and width <= 0 or samples is not None and samples <= 0:
        raise InputError("render: width and samples must be positive")
    return replace(q, width=q.width if width is None else width,
                   samples=q.samples if samples is None else samples,
                   denoise=q.denoise if denoise is None else denoise)
