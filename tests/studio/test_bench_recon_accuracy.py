"""Hull vs truth scoring on a tiny analytic scene (the full-size numbers are `studio bench recon-accuracy`)."""

import numpy as np
import pytest

from calib.plane import Plane
from studio.bench.recon_accuracy import score_frame, summarize
from studio.canonical.light_sampling import appc_lights
from recon.frame import HullOptions
from recon.mesh import Mesh
from recon.raster import rasterize_silhouette
from tests.recon.shapes import capsule_person, ring_cameras


def test_score_of_a_capsule_person():
    v, f = capsule_person(height=1.7, g=(0.1, 0.0), stride=0.0)
    cams = ring_cameras(8, jitter=0.4, image_size=(240, 180), target=(0.1, 0.0, 0.9))
    masks = [rasterize_silhouette(v, f, c) for c in cams]
    lights = appc_lights(np.random.default_rng(0), [0.1, 0, 0], 3)
    s = score_frame(cams, masks, Plane.floor(), v, f, [0.1, 0.0, 0.0], 1.7, lights, HullOptions(resolution=64), 64)
    assert s.iou.shape == (3,) and np.all(s.iou > 0.85)
    assert np.all(s.missed < 0.05)  # the hull contains the subject, up to the voxels
    assert np.allclose(s.iou, (1 - s.missed) / (1 + s.extra), atol=1e-9)  # shares of the true shadow
    assert s.g_err_cm < 3 and s.h_err_pct < 3
    row = summarize([s, s])
    assert row["frames"] == 2 and row["lights"] == 6
    assert row["shadow_iou_mean"] == pytest.approx(s.iou.mean())
    assert sum(b["lights"] for b in row["iou_by_light_elevation_deg"].values()) == 6


def test_overlay_colours_a_bigger_hull_red_only():
    from calib.virtual import CanonicalFrame
    from studio.bench.recon_accuracy import OVERLAY_COLOURS, shadow_overlay
    from tests.recon.shapes import sphere

    v, f = sphere(0.3, subdivisions=3)
    frame = CanonicalFrame(np.array([0.0, 0.0, 0.0]), 0.8, n=64)  # O at 0.4 m up; spheres around it
    v = v + [0, 0, 0.4]
    big = Mesh((v - [0, 0, 0.4]) * 1.2 + [0, 0, 0.4], f)
    img = shadow_overlay(big, v, f, frame, np.array([2.0, 0.0, 2.0]))
    colours = {tuple(c) for c in img.reshape(-1, 3)}
    assert OVERLAY_COLOURS["both"] in colours and OVERLAY_COLOURS["extra"] in colours
    assert OVERLAY_COLOURS["missed"] not in colours
