"""The CNN-input checks of studio.canonical.ood: mask shape, light range, root doubt (tiny analytic cases)."""

import json

import numpy as np
import pytest

from calib.camera import Camera
from calib.errors import InputError
from calib.plane import Plane
from calib.virtual import CanonicalFrame
from recon.raster import rasterize_silhouette
from studio.canonical import ood
from studio.canonical.canonicalize import estimate_subject
from studio.canonical.light_sampling import LIGHT_HEIGHT, LIGHT_RADIUS
from studio.canonical.predict import DEFAULT_WEIGHTS

N = 128


# ----- canonical masks drawn in body units ---------------------------------------------------------
def _figure(arms_up=False) -> np.ndarray:
    """(N, N) bool, canonical: a walking figure (head and torso ellipses, two legs apart, arms
    hanging a little out, or straight up above the head), scaled so that its whole extent spans
    rows 16-102 as the training masks do (the frame's h comes from the mask's top)."""
    import cv2

    top = 1.22 if arms_up else 1.0  # body units: 0 = soles, 1 = crown
    scale = (102 - 16) / top

    def px(x, y):
        return int(round(62 + x * scale)), int(round(102 - y * scale))

    m = np.zeros((N, N), np.uint8)
    for (x, y), (a, b) in [((0.0, 0.93), (0.055, 0.07)), ((0.0, 0.66), (0.10, 0.21))]:  # head, torso
        cv2.ellipse(m, px(x, y), (int(round(a * scale)), int(round(b * scale))), 0, 0, 360, 1, -1)
    limbs = [[(-0.07, 0.50), (0.0, 0.48), (-0.12, 0.0), (-0.19, 0.0)],  # legs
             [(0.0, 0.48), (0.07, 0.50), (0.22, 0.02), (0.15, 0.0)]]
    if arms_up:
        limbs += [[(-0.11, 0.80), (-0.06, 0.80), (-0.06, 1.22), (-0.11, 1.22)],
                  [(0.06, 0.80), (0.11, 0.80), (0.11, 1.22), (0.06, 1.22)]]
    else:
        limbs += [[(-0.08, 0.82), (-0.12, 0.81), (-0.24, 0.45), (-0.20, 0.44)],
                  [(0.08, 0.82), (0.12, 0.81), (0.16, 0.44), (0.12, 0.43)]]
    for quad in limbs:
        cv2.fillPoly(m, [np.array([px(*p) for p in quad])], 1)
    return m.astype(bool)


@pytest.fixture(scope="module")
def shipped():
    model = ood.MaskShapeModel.load()
    assert model is not None, f"no shipped statistics next to {DEFAULT_WEIGHTS}"
    return model


def test_the_shipped_statistics_sit_next_to_the_weights(shipped):
    path = ood.default_path()
    assert path == DEFAULT_WEIGHTS.with_name("shadow_cnn_128.ood.json") and path.is_file()
    assert shipped.mean.shape == (len(ood.DESCRIPTOR_NAMES),) and 0 < shipped.threshold < 100
    assert shipped.source["entries"] > 1000 and shipped.source["quantile"] == ood.SHAPE_QUANTILE


def test_a_person_like_mask_is_usual_and_mirrors_score_the_same(shipped):
    m = _figure()
    assert shipped.distance(m) < shipped.threshold
    assert shipped.unusual(m) is None
    assert shipped.distance(m[:, ::-1]) == pytest.approx(shipped.distance(m), rel=1e-9)
    assert shipped.distance(m.astype(np.float32) * 0.9) == pytest.approx(shipped.distance(m))  # thresholded at 0.5


def test_a_bar_and_raised_arms_are_unusual(shipped):
    bar = np.zeros((N, N), bool)
    bar[70:90, 10:118] = True
    for m in (bar, _figure(arms_up=True)):
        assert shipped.distance(m) > shipped.threshold
        assert "unusual mask shape" in shipped.unusual(m)
    assert shipped.distance(np.zeros((N, N))) == np.inf


def test_missing_and_corrupt_statistics(tmp_path):
    assert ood.MaskShapeModel.load(tmp_path / "none.ood.json") is None
    bad = tmp_path / "bad.ood.json"
    bad.write_text("{not json")
    with pytest.raises(InputError, match="bad.ood.json"):
        ood.MaskShapeModel.load(bad)
    bad.write_text(json.dumps({"descriptor_version": ood.DESCRIPTOR_VERSION, "mean": [1, 2]}))
    with pytest.raises(InputError, match="bad.ood.json.*not a mask shape model"):
        ood.MaskShapeModel.load(bad)
    bad.write_text("[1, 2]")
    with pytest.raises(InputError, match="bad.ood.json.*not a mask shape model"):
        ood.MaskShapeModel.load(bad)
    bad.write_text(json.dumps({"descriptor_version": 0, "mean": [], "scale": [], "precision": [], "threshold": 1}))
    with pytest.raises(InputError, match="bad.ood.json.*descriptor version 0"):
        ood.MaskShapeModel.load(bad)


def test_fit_save_load_round_trip(tmp_path):
    x = np.random.default_rng(0).normal(size=(400, len(ood.DESCRIPTOR_NAMES)))
    model = ood.MaskShapeModel.fit(x, {"datasets": ["made up"]})
    d = model.distances(x)
    assert np.mean(d > model.threshold) == pytest.approx(0.01, abs=0.003)
    back = ood.MaskShapeModel.load(model.save(tmp_path / "m.ood.json"))
    np.testing.assert_allclose(back.distances(x), d, rtol=1e-6)
    assert back.source["datasets"] == ["made up"] and back.threshold == pytest.approx(model.threshold, abs=1e-4)


def test_ledoit_wolf_shrinks_towards_the_mean_variance():
    rng = np.random.default_rng(1)
    white = rng.normal(size=(20, 20))
    assert ood.ledoit_wolf(white)[1] == pytest.approx(1.0, abs=0.3)  # the truth is mu I: shrink (nearly) all the way
    x = rng.normal(size=(30, 20)) @ (np.eye(20) + np.tril(np.ones((20, 20))))  # strongly correlated
    cov, shrink = ood.ledoit_wolf(x)
    assert 0 < shrink < 0.5
    emp = np.cov(x.T, bias=True)
    np.testing.assert_allclose(cov, (1 - shrink) * emp + shrink * np.trace(emp) / 20 * np.eye(20), atol=1e-12)


# ----- lights --------------------------------------------------------------------------------------
def test_light_range_uses_the_training_ranges():
    frame = CanonicalFrame([0.5, -0.2, 0.0], 1.7)
    assert ood.light_in_range(frame, [3.5, -0.2, 2.5]) is None  # 3 m away, 2.5 m up
    far = ood.light_in_range(frame, [9.5, -0.2, 2.5])
    assert far == f"light 9.0 m from the subject; training used {LIGHT_RADIUS[0]:g}-{LIGHT_RADIUS[1]:g} m"
    high = ood.light_in_range(frame, [3.5, -0.2, 5.0], Plane.floor())
    assert f"5.00 m above the floor; training used {LIGHT_HEIGHT[0]:g}-{LIGHT_HEIGHT[1]:g} m" in high
    assert ood.light_in_range(frame, [0.5, -0.2, 3.0]) is not None  # straight above: 0 m across


# ----- the root ------------------------------------------------------------------------------------
def _box(lo, hi):
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    v = lo + corners * (hi - lo)
    f = [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
         [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]]
    return v, np.array(f)


def _mesh(boxes):
    vs, fs, k = [], [], 0
    for lo, hi in boxes:
        v, f = _box(lo, hi)
        vs.append(v)
        fs.append(f + k)
        k += len(v)
    return np.concatenate(vs), np.concatenate(fs)


STANDING = [((-0.16, -0.06, 0.0), (-0.04, 0.06, 0.85)), ((0.04, -0.06, 0.0), (0.16, 0.06, 0.85)),  # legs
            ((-0.2, -0.1, 0.85), (0.2, 0.1, 1.45)), ((-0.1, -0.1, 1.48), (0.1, 0.1, 1.72)),        # torso, head
            ((-0.29, -0.05, 0.85), (-0.21, 0.05, 1.42)), ((0.21, -0.05, 0.85), (0.29, 0.05, 1.42))]  # arms


def _camera():
    return Camera.look_at([3.5, -1.5, 2.2], [0.0, 0.0, 0.9], image_size=(320, 240), fov_deg=50)


def test_no_root_doubt_on_a_plain_standing_figure():
    cam = _camera()
    mask = rasterize_silhouette(*_mesh(STANDING), cam)
    est = estimate_subject(mask, cam)
    ev = ood.root_evidence(mask, cam, estimate=est)
    assert abs(ev["lateral"]) < 0.1 and ev["spread"] < ood.ROOT_SPREAD_M
    assert ood.root_doubt(mask, cam) is None


def test_root_doubt_on_a_blob_hanging_below_and_beside_the_feet():
    cam = _camera()
    to_cam = np.array([3.5, -1.5, 0.0]) / np.linalg.norm([3.5, -1.5])
    side = np.cross([0.0, 0.0, 1.0], to_cam)
    c = 0.55 * side + 0.45 * to_cam  # beside the feet and nearer the camera, so lower in the image
    blob = ((c[0] - 0.06, c[1] - 0.06, 0.12), (c[0] + 0.06, c[1] + 0.06, 0.3))
    mask = rasterize_silhouette(*_mesh(STANDING + [blob]), cam)
    est = estimate_subject(mask, cam)
    assert np.linalg.norm(est.g[:2] - c[:2]) < np.linalg.norm(est.g[:2])  # g was taken from the blob
    reason = ood.root_doubt(mask, cam, Plane.floor(), estimate=est)
    assert reason is not None and "to the side of the body's axis" in reason
