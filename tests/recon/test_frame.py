"""One frame end to end, and bad input: empty masks, inconsistent calibration, the camera to blame."""

import numpy as np
import pytest

from calib.camera import Camera
from calib.errors import InputError
from calib.plane import Plane
from recon.diagnose import mask_coverage
from recon.frame import HullOptions, reconstruct_frame
from recon.raster import rasterize_silhouette
from recon.shapes import capsule_person, ring_cameras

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
