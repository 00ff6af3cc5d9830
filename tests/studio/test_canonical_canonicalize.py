import numpy as np
import pytest

from calib.camera import Camera
from calib.errors import InputError
from calib.virtual import CanonicalFrame
from recon.raster import rasterize_silhouette
from studio.canonical.canonicalize import canonical_mask, estimate_subject, mask_from_canonical
from tests.studio.standin import StandInPerson


def _pole(g, h, r=0.04, k=16):
    """A thin vertical cylinder (V, 3), (F, 3) standing on the floor at g."""
    a = np.linspace(0, 2 * np.pi, k, endpoint=False)
    ring = np.c_[r * np.cos(a), r * np.sin(a)]
    v = np.vstack([np.c_[ring, np.zeros(k)], np.c_[ring, np.full(k, h)]]) + [g[0], g[1], 0]
    f = [[i, (i + 1) % k, k + i] for i in range(k)] + [[(i + 1) % k, k + (i + 1) % k, k + i] for i in range(k)]
    f += [[0, i, i + 1] for i in range(1, k - 1)] + [[k, k + i + 1, k + i] for i in range(1, k - 1)]
    return v, np.array(f)


def _camera(distorted=True):
    dist = [-0.08, 0.01, 0, 0, 0] if distorted else None
    return Camera.look_at([3.0, -2.0, 2.2], [0.3, 0.2, 0.9], image_size=(320, 240), fov_deg=55, dist=dist)


def test_g_and_h_of_a_pole_from_one_distorted_camera():
    g, h = np.array([0.3, 0.2, 0.0]), 1.7
    v, f = _pole(g, h)
    cam = _camera()
    est = estimate_subject(rasterize_silhouette(v, f, cam), cam)
    assert np.linalg.norm(est.g - g) < 0.06  # the pole's radius plus a pixel
    assert abs(est.h - h) / h < 0.03


def test_round_trip_matches_within_one_pixel_at_the_border():
    cv2 = pytest.importorskip("cv2")
    person = StandInPerson()
    v = person.pose(3.0) + [0.3, 0.2, 0.0]
    cam = _camera()
    mask = rasterize_silhouette(v, person.faces, cam)
    est = estimate_subject(mask, cam)
    frame = CanonicalFrame(est.g, est.h, n=384)  # texels no larger than the camera's pixels here
    canon = canonical_mask(mask, cam, frame)
    back = mask_from_canonical(canon, cam, frame) >= 0.5
    diff = back != mask
    m8 = mask.astype(np.uint8)
    d_in = cv2.distanceTransform(m8, cv2.DIST_L2, 3)
    d_out = cv2.distanceTransform(1 - m8, cv2.DIST_L2, 3)
    border_dist = np.where(mask, d_in, d_out)
    assert diff.sum() < 0.05 * mask.sum()
    assert not diff.any() or border_dist[diff].max() <= 1.5


def test_canonical_mask_is_independent_of_zoom():
    person = StandInPerson()
    v = person.pose(0.0)
    cam = _camera(distorted=False)
    frames = []
    zoomed = cam.K.copy()
    zoomed[0, 0] *= 1.3
    zoomed[1, 1] *= 1.3
    for c in (cam, cam.replace(K=zoomed)):
        m = rasterize_silhouette(v, person.faces, c)
        frames.append(canonical_mask(m, c, CanonicalFrame([0, 0, 0], 1.75, n=64)) >= 0.5)
    inter = (frames[0] & frames[1]).sum()
    assert inter / (frames[0] | frames[1]).sum() > 0.9


def test_empty_mask_and_size_mismatch_are_input_errors():
    cam = _camera()
    with pytest.raises(InputError, match="empty"):
        estimate_subject(np.zeros((240, 320), bool), cam)
    with pytest.raises(InputError, match="mask is"):
        estimate_subject(np.zeros((10, 10), bool), cam)

