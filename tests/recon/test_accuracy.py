"""Hull vs truth scoring on a tiny analytic scene (the full-size numbers are `studio bench recon-accuracy`)."""

import numpy as np
import pytest

from calib.plane import Plane
from recon.accuracy import LIGHT_HEIGHT, LIGHT_RADIUS, appc_lights, score_frame, summarize
from recon.frame import HullOptions
from recon.raster import rasterize_silhouette
from recon.shapes import capsule_person, ring_cameras


def test_lights_follow_the_paper():
    g = np.array([0.5, -0.2, 0.0])
    L = appc_lights(g, 200, np.random.default_rng(1))
    r = np.linalg.norm(L[:, :2] - g[:2], axis=1)
    assert LIGHT_RADIUS[0] <= r.min() and r.max() <= LIGHT_RADIUS[1]
    assert LIGHT_HEIGHT[0] <= L[:, 2].min() and L[:, 2].max() <= LIGHT_HEIGHT[1]


def test_score_of_a_capsule_person():
    v, f = capsule_person(height=1.7, g=(0.1, 0.0), stride=0.0)
    cams = ring_cameras(8, jitter=0.4, image_size=(240, 180), target=(0.1, 0.0, 0.9))
    masks = [rasterize_silhouette(v, f, c) for c in cams]
    lights = appc_lights([0.1, 0, 0], 3, np.random.default_rng(0))
    s = score_frame(cams, masks, Plane.floor(), v, f, [0.1, 0.0, 0.0], 1.7, lights, HullOptions(resolution=64), 64)
    assert s.iou.shape == (3,) and np.all(s.iou > 0.85)
    assert np.all(s.missed < 0.05)  # the hull contains the subject, up to the voxels
    assert np.allclose(s.iou, (1 - s.missed) / (1 + s.extra), atol=1e-9)  # shares of the true shadow
    assert s.g_err < 0.03 and s.h_err < 0.03
    row = summarize([s, s])
    assert row["frames"] == 2 and row["lights"] == 6
    assert row["shadow_iou_mean"] == pytest.approx(s.iou.mean())
    assert sum(b["lights"] for b in row["iou_by_light_elevation_deg"].values()) == 6


def test_overlay_colours_a_bigger_hull_red_only():
    from calib.virtual import CanonicalFrame
    from recon.accuracy import OVERLAY_COLOURS, shadow_overlay
    from recon.mesh import Mesh
    from recon.shapes import sphere

    v, f = sphere(0.3, subdivisions=3)
    frame = CanonicalFrame(np.array([0.0, 0.0, 0.0]), 0.8, n=64)  # O at 0.4 m up; spheres around it
    v = v + [0, 0, 0.4]
    big = Mesh((v - [0, 0, 0.4]) * 1.2 + [0, 0, 0.4], f)
    img = shadow_overlay(big, v, f, frame, np.array([2.0, 0.0, 2.0]))
    colours = {tuple(c) for c in img.reshape(-1, 3)}
    assert OVERLAY_COLOURS["both"] in colours and OVERLAY_COLOURS["extra"] in colours
    assert OVERLAY_COLOURS["missed"] not in colours
