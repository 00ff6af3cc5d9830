"""Cycles renders of the shadow scene at tiny size: content, not just files."""

import numpy as np
import pytest

from calib.camera import Camera
from calib.virtual import CanonicalFrame
from recon.raster import rasterize_silhouette
from recon.shadow import canonical_shadow
from studio.bench import standins
from studio.render import shadow_masks as sm
from studio.render.gobo import QUAD, gobo_distance, gobo_matrix
from studio.render.layout import FLOOR_ID, default_layout, receivers
from studio.render.lights import LightSpec

pytestmark = pytest.mark.slow

G, H = np.zeros(3), 1.75
KEY = LightSpec(position=(-1.5, -1.2, 3.5), name="key")
FILL = LightSpec(position=(2.0, -2.5, 3.0), name="fill")
CAM = Camera.look_at([1.2, -5.0, 1.7], [0.6, 0.6, 0.6], image_size=(64, 48), fov_deg=60)


def _scene(lights, camera=CAM, samples=4, multi_light="superpose"):
    from studio.render.scene import ShadowScene

    layout = default_layout(G, H, lights[0].L, camera.center)
    frame = CanonicalFrame(G, H, n=128)
    v, f = standins.standing_figure(G, H, facing_deg=-60)
    tex = {s.name: canonical_shadow(v, f, frame, s.L) for s in lights}
    ss = ShadowScene(camera, layout, lights, samples=samples, denoise=False, multi_light=multi_light)
    ss.set_frame(frame, tex, (v, f))
    return ss, layout, frame, (v, f), tex


@pytest.fixture(scope="module")
def key_scene():
    return _scene([KEY])


@pytest.mark.parametrize("variant", ["hull", "canonical"])
def test_shadowed_floor_is_darker_than_lit_floor(key_scene, variant):
    ss, layout, frame, (v, f), tex = key_scene
    img, seconds = ss.render(variant)
    assert img.shape == (48, 64, 4) and seconds > 0
    recv = receivers(layout)
    hits = sm.cast_receivers(CAM, recv)
    lit = sm.lit_mask(hits, KEY.L, recv) & (hits.rid == FLOOR_ID)
    shadow = sm.mesh_shadow(hits.points.reshape(-1, 3), KEY.L, v, f).reshape(lit.shape) & lit
    assert 3 <= shadow.sum() and (lit & ~shadow).sum() > 100
    lum = img[..., :3].mean(axis=2)
    assert lum[shadow].mean() < 0.5 * lum[lit & ~shadow].mean()
    none, _ = ss.render("none")
    none_lum = none[..., :3].mean(axis=2)
    assert none_lum[shadow].mean() > 2 * lum[shadow].mean()  # no subject shadow without a caster


def test_gobo_is_invisible_to_the_camera(key_scene):
    """A camera looking straight through the gobo sees the scene behind it, not the card."""
    ss, layout, frame, (v, f), tex = key_scene
    d = gobo_distance(frame, KEY.L)
    corners = (np.c_[QUAD, np.ones(4)] @ gobo_matrix(frame, KEY.L, d).T)[:, :3]
    mid = corners.mean(axis=0)
    cam = Camera.look_at(mid + [1.6, -1.0, 0.2], mid, image_size=(64, 48), fov_deg=50)
    from studio.render.blender_camera import apply_camera

    apply_camera(ss.camera_obj, ss.scene, cam)
    try:
        on_card = rasterize_silhouette(corners, [[0, 1, 2], [0, 2, 3]], cam)
        assert on_card.sum() > 200
        recv = receivers(layout)
        hits = sm.cast_receivers(cam, recv)
        pts = hits.points.reshape(-1, 3)
        shadowed = sm.gobo_shadow(pts, KEY.L, frame, tex["key"], d).reshape(on_card.shape)
        keep = on_card & ~shadowed & hits.valid
        assert keep.sum() > 100
        with_gobo, _ = ss.render("canonical")
        without, _ = ss.render("none")
        diff = np.abs(with_gobo[..., :3] - without[..., :3]).mean(axis=2)
        assert diff[keep].mean() < 0.01
        ss.gobos[0].visible_camera = True  # control: a visible card would show
        seen, _ = ss.render("canonical")
        ss.gobos[0].visible_camera = False
        assert np.abs(seen[..., :3] - without[..., :3]).mean(axis=2)[keep].mean() > 0.02
    finally:
        apply_camera(ss.camera_obj, ss.scene, CAM)


@pytest.mark.parametrize("variant", ["hull", "canonical"])
def test_two_lights_equal_the_sum_of_their_layers(variant):
    """Fixed seed, denoiser off, 64 samples at 64x48; tolerance: mean |diff| < 3 % of the mean."""
    ss, *_ = _scene([KEY, FILL], samples=64, multi_light="link")
    both, _ = ss.render(variant)  # one render: hull blocks both; gobos shadow-linked to their light
    layers = ss.render_layers(variant)
    total = layers[0][..., :3] + layers[1][..., :3]
    err = np.abs(both[..., :3] - total).mean() / total.mean()
    assert err < 0.03, err
    # each layer is lit by its own light only: they differ, and both contribute
    assert 0.2 < layers[0][..., :3].mean() / total.mean() < 0.8
