"""One frame end to end, and bad input: empty masks, inconsistent calibration, the camera to blame."""

import numpy as np
import pytest

from calib.camera import Camera
from calib.errors import InputError
from calib.plane import Plane
from recon.diagnose import mask_coverage
from recon.frame import HullOptions, reconstruct_frame
from recon.raster import rasterize_silhouette
from tests.recon.shapes import capsule_person, ring_cameras

OPTS = HullOptions(resolution=48, smooth=5)


@pytest.fixture(scope="module")
def scene():
    v, f = capsule_person(height=1.7, g=(0.1, 0.2))
    cams = ring_cameras(6, jitter=0.4, image_size=(240, 180), target=(0.1, 0.2, 0.9))
    return v, f, cams, [rasterize_silhouette(v, f, c) for c in cams]


def test_frame_gives_g_and_h(scene):
    v, f, cams, masks = scene
    out = reconstruct_frame(cams, masks, Plane.floor(), HullOptions(resolution=96))
    assert out.h == pytest.approx(1.7, rel=0.03)
    assert np.linalg.norm(out.g - [0.1, 0.2, 0.0]) < 0.05
    assert set(out.ms) == {"bounds", "carve", "pieces", "mesh", "subject"}


def test_empty_mask_names_the_camera(scene):
    v, f, cams, masks = scene
    masks = list(masks)
    masks[2] = np.zeros_like(masks[2])
    with pytest.raises(InputError, match="cam02.*empty"):
        reconstruct_frame(cams, masks, Plane.floor(), OPTS)


def test_camera_looking_away_is_blamed(scene):
    v, f, cams, masks = scene
    bad = cams[3]
    turned = Camera.look_at(bad.center, bad.center + (bad.center - [0.1, 0.2, 0.9]), image_size=bad.image_size,
                            fov_deg=50, name=bad.name)
    cams = cams[:3] + [turned] + cams[4:]
    with pytest.raises(InputError, match="camera 'cam03' disagrees most") as e:
        reconstruct_frame(cams, masks, Plane.floor(), OPTS)
    assert "\n" not in str(e.value)


def test_coverage_is_high_for_consistent_cameras(scene):
    v, f, cams, masks = scene
    cover = mask_coverage(cams, masks)
    assert min(cover.values()) > 0.9


def test_a_part_floating_free_of_the_body_is_kept(scene):
    from tests.recon.shapes import sphere

    v, f, cams, _ = scene
    hand = np.array([0.1, 0.75, 1.0])  # a fist 0.25 m beside the arm's end, like RobotExpressive's hands
    hv, hf = sphere(0.07, hand, subdivisions=3)
    v2, f2 = np.concatenate([v, hv]), np.concatenate([f, hf + len(v)])
    masks = [rasterize_silhouette(v2, f2, c) for c in cams]
    out = reconstruct_frame(cams, masks, Plane.floor(), HullOptions(resolution=64, smooth=5))
    assert sum(out.pieces.kept) >= 2
    assert np.min(np.linalg.norm(out.mesh.vertices - hand, axis=1)) < 0.09
    for cam, m in zip(cams, masks):  # the hull's silhouette covers the hand in every view
        assert (rasterize_silhouette(out.mesh.vertices, out.mesh.faces, cam) & m).sum() > 0.97 * m.sum()
