"""Stand-in demonstrations: hard vs soft shadows and contact shadows, as images and numbers."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from calib.camera import Camera
from calib.fileio import write_image_atomic, write_json_atomic
from calib.virtual import CanonicalFrame
from studio.console import info
from studio.render import contact, shadow_masks as sm, standins
from studio.render.gobo import gobo_distance
from studio.render.layout import default_layout
from studio.render.lights import LightSpec

G, H = np.zeros(3), 1.75
KEY = LightSpec(position=(-1.5, -1.2, 3.5), name="key")
VIEW = dict(center=[1.2, -5.0, 1.7], target=[0.6, 0.6, 0.6], fov_deg=60)


def _label(img, text):
    import cv2

    out = np.ascontiguousarray(img)
    cv2.putText(out, text, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 2, cv2.LINE_AA)
    cv2.putText(out, text, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
    return out


def _figure_scene(camera, light, samples, n=256):
    from studio.render.scene import ShadowScene

    frame = CanonicalFrame(G, H, n=n)
    v, f = standins.standing_figure(G, H, facing_deg=-60)
    tex = {light.name: standins.canonical_shadow(v, f, frame, light.L)}
    ss = ShadowScene(camera, default_layout(G, H, light.L, VIEW["center"]), [light], samples=samples,
                     denoise=True, texture_size=n)
    ss.set_frame(frame, tex, (v, f))
    return ss, frame, (v, f), tex


def hard_vs_soft(out: Path, width: int = 320, samples: int = 32, radius: float = 0.12) -> dict:
    """Canonical-gobo renders: hard point light, soft sphere light, soft area light, side by side."""
    from recon.raster import rasterize_silhouette
    from studio.render.composite import composite
    from studio.render.cycles import to_srgb8

    cam = Camera.look_at([0.9, -3.2, 1.5], [0.5, 0.6, 0.6], image_size=(width, width * 3 // 4), fov_deg=60)
    mask = rasterize_silhouette(*standins.standing_figure(G, H, facing_deg=-60), cam).astype(np.uint8) * 255
    tiles, times = [], {}
    for label, spec in [("hard (radius 0)", KEY), (f"sphere r={radius} m", replace(KEY, radius=radius)),
                        (f"area disc r={radius} m", replace(KEY, kind="area", radius=radius))]:
        ss, *_ = _figure_scene(cam, spec, samples)
        img, t = ss.render("canonical")
        times[label] = t
        tiles.append(_label(to_srgb8(composite(img, mask)), label))
    write_image_atomic(out / "hard_vs_soft.png", np.concatenate(tiles, axis=1), force=True)
    return times


def contact_shadows(out: Path, width: int = 320, samples: int = 32) -> dict:
    """Close-up on the feet: the true mesh's own shadow vs the gobo of its canonical shadow."""
    from studio.render.composite import composite
    from studio.render.cycles import to_srgb8
    from recon.raster import rasterize_silhouette

    cam = Camera.look_at([1.3, -1.6, 0.9], [0.0, 0.15, 0.05], image_size=(width, width * 3 // 4), fov_deg=45)
    ss, frame, (v, f), tex = _figure_scene(cam, KEY, samples)
    mask = rasterize_silhouette(v, f, cam).astype(np.uint8) * 255
    tiles = []
    for variant, label in [("hull", "true mesh shadow"), ("canonical", "gobo (canonical shadow)")]:
        img, _ = ss.render(variant)
        tiles.append(_label(to_srgb8(composite(img, mask)), label))
    write_image_atomic(out / "contact_shadows.png", np.concatenate(tiles, axis=1), force=True)
    ring = contact.floor_ring(v, f, reach=0.02)
    true = sm.mesh_shadow(ring, KEY.L, v, f)
    gobo = sm.gobo_shadow(ring, KEY.L, frame, tex["key"], gobo_distance(frame, KEY.L))
    return {"ring_points": int(len(ring)), "true_shadow_fraction": float(true.mean()),
            "coverage": contact.contact_coverage(true, gobo), "iou": sm.iou(true, gobo)}


def run_demo(out: Path, width: int = 320, samples: int = 32) -> dict:
    """Both demonstrations into ``out`` (PNG images + demo.json)."""
    out = Path(out)
    result = {"hard_vs_soft_seconds": hard_vs_soft(out, width, samples),
              "contact_2cm": contact_shadows(out, width, samples)}
    write_json_atomic(out / "demo.json", result, force=True)
    info(f"render demo: wrote {out}/hard_vs_soft.png, contact_shadows.png, demo.json")
    return result
