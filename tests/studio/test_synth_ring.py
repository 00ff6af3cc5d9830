import numpy as np
import pytest

from calib.errors import InputError
from studio.synth.ring import RingSpec, framing_focal, ring_azimuths, ring_cameras, ring_rig, subject_target


def _box_points(h=1.7, half=0.3):
    """(8, 3) world: the corners of a person-sized box standing on z = 0 at the origin."""
    x, y, z = np.meshgrid([-half, half], [-half, half], [0.0, h], indexing="ij")
    return np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)


def test_ring_places_cameras_in_ranges_and_looks_at_mid_height():
    pts = _box_points()
    spec = RingSpec(n=8, image_size=(64, 48))
    cams = ring_cameras(spec, pts, np.random.default_rng(3))
    assert [c.name for c in cams] == [f"cam{i:02d}" for i in range(8)]
    target = subject_target(pts)
    np.testing.assert_allclose(target, [0, 0, 0.85])
    for c in cams:
        r = np.hypot(*(c.center[:2] - target[:2]))
        assert 3.0 <= r <= 5.0 and 1.5 <= c.center[2] <= 3.0
        # the target projects to the principal point
        np.testing.assert_allclose(c.project(target[None])[0], c.K[:2, 2], atol=1e-9)
        assert not c.has_distortion


def _azimuths(cams):
    return np.arctan2([c.center[1] for c in cams], [c.center[0] for c in cams])


def _sorted_gaps(angles, period):
    a = np.sort(np.mod(angles, period))
    return np.diff(np.r_[a, a[0] + period])


def test_even_ring_spreads_azimuths_with_bounded_jitter():
    cams = ring_cameras(RingSpec(n=6, jitter=0.3, layout="even"), _box_points(), np.random.default_rng(0))
    spacing = 2 * np.pi / 6
    jitter = 0.3 * np.pi / 6  # the jitter is a fraction of the direction spacing 180 / n
    assert np.all(np.abs(_sorted_gaps(_azimuths(cams), 2 * np.pi) - spacing) <= jitter + 1e-9)


@pytest.mark.parametrize("n", [4, 8, 16])
def test_staggered_ring_spreads_silhouette_directions(n):
    cams = ring_cameras(RingSpec(n=n, jitter=0.3), _box_points(), np.random.default_rng(0))
    az = _azimuths(cams)
    step = np.pi / n
    # directions (azimuth mod 180) evenly spread: no two cameras face each other
    assert np.all(np.abs(_sorted_gaps(az, np.pi) - step) <= 0.3 * step + 1e-9)
    # and the cameras still go all the way round: no azimuth gap over one ring step + one direction step
    assert _sorted_gaps(az, 2 * np.pi).max() <= 2 * np.pi / n + step + 0.3 * step + 1e-9
    even = ring_azimuths(n, "even")
    opposite = np.abs(np.angle(np.exp(1j * (even[:, None] - even[None] - np.pi))))
    assert (opposite < 1e-9).any()  # the even ring of an even n is made of facing pairs


def test_staggered_equals_even_for_odd_n():
    a, b = (np.sort(np.mod(ring_azimuths(5, k), 2 * np.pi)) for k in ("staggered", "even"))
    np.testing.assert_allclose(a, b, atol=1e-12)


def test_subject_fills_the_tighter_direction():
    pts = _box_points()
    spec = RingSpec(n=4, image_size=(640, 480), fill=0.8)
    for c in ring_cameras(spec, pts, np.random.default_rng(1)):
        uv = c.project(pts)
        assert c.in_image(uv).all()
        extent = np.abs(uv - c.K[:2, 2]).max(axis=0) / (0.5 * np.array(c.image_size))
        assert extent.max() == pytest.approx(0.8, abs=1e-6)


def test_framing_focal_scales_with_distance():
    pts = _box_points()
    f3 = framing_focal([3, 0, 1], [0, 0, 0.85], pts, (640, 480), 0.8)
    f6 = framing_focal([6, 0, 1], [0, 0, 0.85], pts, (640, 480), 0.8)
    assert 1.8 < f6 / f3 < 2.2


def test_seed_reproducible_and_distortion_optional():
    pts = _box_points()
    a = ring_rig(RingSpec(n=3), pts, seed=5)
    b = ring_rig(RingSpec(n=3), pts, seed=5)
    c = ring_rig(RingSpec(n=3), pts, seed=6)
    np.testing.assert_array_equal(a["cam01"].t, b["cam01"].t)
    assert not np.allclose(a["cam01"].t, c["cam01"].t)
    assert a.floor is not None and a.floor.offset == 0.0
    d = ring_rig(RingSpec(n=3, distortion=True), pts, seed=5)
    assert all(cam.has_distortion and abs(cam.dist[0]) <= 0.12 for cam in d.cameras.values())


@pytest.mark.parametrize("kwargs", [dict(n=0), dict(radius=(5, 3)), dict(height=(0, 2)),
                                    dict(image_size=(4, 4)), dict(fill=1.5)])
def test_bad_specs_are_input_errors(kwargs):
    with pytest.raises(InputError):
        RingSpec(**kwargs)
