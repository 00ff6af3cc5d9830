"""Stand-in demonstrations: hard vs soft shadows and contact shadows, as images and numbers."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from calib.camera import Camera
from calib.fileio import write_image_atomic, write_json_atomic
from calib.plane import Plane
from calib.virtual import CanonicalFrame
from recon.raster import rasterize_silhouette
from recon.shadow import canonical_shadow
from reports.metrics import iou
from studio.bench import standins
from studio.console import info
from studio.render import contact, shadow_masks as sm
from studio.render.composite import composite
from studio.render.cycles import to_srgb8
from studio.render.gobo import gobo_distance
from studio.render.layout import default_layout
from studio.render.lights import LightSpec
from studio.render.scene import ShadowScene
from studio.synth.characters import make_character
from studio.synth.sequence import subject_truth

G, H = np.zeros(3), 1.75
KEY = LightSpec(position=(-1.5, -1.2, 3.5), name="key")
VIEW = dict(center=[1.2, -5.0, 1.7], target=[0.6, 0.6, 0.6], fov_deg=60)


def _label(img, text):
    import cv2

    out = np.ascontiguousarray(img)
    cv2.putText(out, text, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 2, cv2.LINE_AA)
    cv2.putText(out, text, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
    return out


def _figure_scene(camera, light, samples, n=256, mesh=None, g=G, h=H):
    """A scene with ``mesh`` ((V, 3) world, (F, 3)) standing at g, default the stand-in figure."""
    frame = CanonicalFrame(g, h, n=n)
    v, f = mesh if mesh is not None else standins.standing_figure(G, H, facing_deg=-60)
    tex = {light.name: canonical_shadow(v, f, frame, light.L)}
    ss = ShadowScene(camera, default_layout(g, h, light.L, VIEW["center"]), [light], samples=samples,
                     denoise=True, texture_size=n)
    ss.set_frame(frame, tex, (v, f))
    return ss, frame, (v, f), tex


def hard_vs_soft(out: Path, width: int = 320, samples: int = 32, radius: float = 0.12) -> dict:
    """Canonical-gobo renders: hard point light, soft sphere light, soft area light, side by side."""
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


def contact_shadows(out: Path, width: int = 320, samples: int = 32, character: str = "CesiumMan",
                    frame_index: int = 0) -> dict:
    """Close-up on the feet of a synthetic character: its true mesh's own shadow vs the gobo."""
    ch = make_character(character)
    v, f = ch.vertices(frame_index), ch.faces
    g, h = subject_truth(v, f, Plane.floor())
    cam = Camera.look_at(g + [1.3, -1.6, 0.9], g + [0.0, 0.15, 0.05], image_size=(width, width * 3 // 4),
                         fov_deg=45)
    ss, frame, _, tex = _figure_scene(cam, KEY, samples, mesh=(v, f), g=g, h=h)
    mask = rasterize_silhouette(v, f, cam).astype(np.uint8) * 255
    tiles = []
    for variant, label in [("hull", f"{character}: true mesh shadow"), ("canonical", "gobo (canonical shadow)")]:
        img, _ = ss.render(variant)
        tiles.append(_label(to_srgb8(composite(img, mask)), label))
    write_image_atomic(out / "contact_shadows.png", np.concatenate(tiles, axis=1), force=True)
    ring = contact.floor_ring(v, f, reach=0.02)
    true = sm.mesh_shadow(ring, KEY.L, v, f)
    gobo = sm.gobo_shadow(ring, KEY.L, frame, tex["key"], gobo_distance(frame, KEY.L))
    return {"character": character, "frame": frame_index, "ring_points": int(len(ring)),
            "true_shadow_fraction": float(true.mean()),
            "coverage": contact.contact_coverage(true, gobo), "iou": iou(true, gobo, axes=None)}


def character_contact(name: str, frames, n: int = 256) -> dict:
    """Contact coverage within 2 cm of the feet for a real synthetic character, per frame.

    The gobo (its true mesh's canonical shadow, at ``n`` texels) against the mesh's own
    shadow, for the demo's key light, on the floor ring around the soles.
    """
    character = make_character(name)
    per_frame = []
    for f in frames:
        v, fc = character.vertices(f), character.faces
        g, h = subject_truth(v, fc, Plane.floor())
        frame = CanonicalFrame(g, h, n=n)
        tex = canonical_shadow(v, fc, frame, KEY.L)
        ring = contact.floor_ring(v, fc, reach=0.02)
        true = sm.mesh_shadow(ring, KEY.L, v, fc)
        gobo = sm.gobo_shadow(ring, KEY.L, frame, tex, gobo_distance(frame, KEY.L))
        per_frame.append({"frame": int(f), "ring_points": int(len(ring)), "coverage": contact.contact_coverage(true, gobo),
                          "true_shadow_fraction": float(true.mean()) if len(ring) else 0.0})
    cov = [r["coverage"] for r in per_frame]
    return {"character": name, "texture_size": n, "mean_coverage": float(np.mean(cov)),
            "min_coverage": float(np.min(cov)), "frames": per_frame}


def run_demo(out: Path, width: int = 320, samples: int = 32, characters=("CesiumMan", "RobotExpressive", "makehuman:mh00"),
             frames=range(0, 24, 4)) -> dict:
    """Both demonstrations into ``out`` (PNG images + demo.json), plus contact numbers on real characters."""
    out = Path(out)
    result = {"hard_vs_soft_seconds": hard_vs_soft(out, width, samples),
              "contact_2cm": contact_shadows(out, width, samples),
              "contact_2cm_characters": [character_contact(c, frames) for c in characters]}
    write_json_atomic(out / "demo.json", result, force=True)
    info(f"render demo: wrote {out}/hard_vs_soft.png, contact_shadows.png, demo.json")
    return result
