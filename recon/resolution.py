"""Model no more than a scene needs: the voxel size and triangle budget derived from the outputs.

The finest thing an output can show is one of its pixels: a texel of the canonical
texture (side ``pad * h / N`` metres) or a render pixel's footprint at the subject
(depth / focal length). A voxel smaller than that adds nothing anyone sees; a voxel
smaller than the input masks' own pixel footprint adds nothing the masks know. The
voxel is the finest output pixel, but no finer than the finest input pixel. The
triangle budget is about two triangles per output pixel of surface. A mesh within
``DECIMATION_SLACK`` times its budget is kept as it is: at the voxel the outputs need,
marching cubes gives about 1.6 times the budget, and decimating that (about 40 ms a frame
at 85k triangles) costs more than the extra triangles cost the shadows, files and renders.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from calib.camera import Camera

DECIMATION_SLACK = 2.0  # decimate only meshes over twice their triangle budget


def footprint(camera: Camera, point) -> float:
    """Metres covered by one pixel of ``camera`` at ``point`` (3,) world (depth / mean focal)."""
    z = float(camera.to_cam(np.asarray(point, float)[None])[0, 2])
    f = 0.5 * (camera.K[0, 0] + camera.K[1, 1])
    return abs(z) / f


@dataclass(frozen=True)
class Resolution:
    """Attributes:
        voxel_size: metres.
        output_pixel: the finest output pixel at the subject, metres.
        input_pixel: the finest input pixel at the subject, metres.
        reason: one line for the console.
    """

    voxel_size: float
    output_pixel: float
    input_pixel: float
    reason: str

    def triangle_budget(self, surface_area: float) -> int:
        """About two triangles per output pixel of surface (``surface_area`` in m^2)."""
        return max(500, int(np.ceil(2.0 * surface_area / self.output_pixel ** 2)))


def choose_resolution(center, height: float, texture_n: int, pad: float, render_cameras: list[Camera],
                      input_cameras: list[Camera]) -> Resolution:
    """The voxel size for a subject of ``height`` m around ``center`` (3,) world."""
    texel = pad * height / texture_n
    render = min((footprint(c, center) for c in render_cameras), default=np.inf)
    inputs = min(footprint(c, center) for c in input_cameras)
    output = min(texel, render)
    voxel = max(output, inputs)
    which = "canonical texel" if texel <= render else "render pixel"
    reason = (f"the finest output pixel is the {which} ({output * 100:.2f} cm; "
              f"texel {texel * 100:.2f} cm at N={texture_n}, render pixel {render * 100:.2f} cm), "
              f"finest input pixel {inputs * 100:.2f} cm")
    return Resolution(voxel, output, inputs, reason)
