"""Fast preview renders (studio.render.fast): static Cycles renders + a per-frame ray-cast composite."""

import numpy as np
import pytest

from calib.camera import Camera
from calib.virtual import CanonicalFrame
from recon.shadow import canonical_shadow
from studio.bench import standins
from studio.render import shadow_masks as sm
from studio.render.fast import FastRenderer, light_points, subpixel_offsets
from studio.render.layout import default_layout, receivers
from studio.render.lights import LightSpec
from studio.render.presets import quality

pytestmark = pytest.mark.slow

G, H = np.zeros(3), 1.75
KEY = LightSpec(position=(-1.5, -1.2, 3.5), name="key", power=800.0)
CAM = Camera.look_at([1.2, -5.0, 1.7], [0.6, 0.6, 0.6], image_size=(64, 48), fov_deg=60)
TINY = quality("tiny", samples=2, denoise=False)


@pytest.fixture(scope="module")
def fast():
    layout = default_layout(G, H, KEY.L, CAM.center)
    fr = FastRenderer(CAM, layout, [KEY], TINY, static_samples=2, indirect="none")
    frame = CanonicalFrame(G, H, n=128)
    v, f = standins.standing_figure(G, H, facing_deg=-60)
    tex = canonical_shadow(v, f, frame, KEY.L).astype(np.uint8) * 255
    return fr, layout, frame, (v, f), tex


def test_static_renders(fast):
    fr = fast[0]
    assert fr.full.shape == (48, 64, 3) and len(fr.direct) == 1
    assert np.all(fr.direct[0] >= 0) and fr.direct[0].max() > 0.1
    # the direct light is part of the full render, which also has bounce light
    assert fr.full.sum() > fr.direct[0].sum()


def test_transparent_gobo_equals_full(fast):
    fr, _, frame, _, tex = fast
    fr.set_frame(frame, {"key": np.zeros_like(tex)})
    img, seconds = fr.render("canonical")
    assert img.shape == (48, 64, 3) and img.dtype == np.float32 and seconds >= 0
    np.testing.assert_allclose(img, fr.full, atol=1e-6)
    fr.set_frame(None)
    np.testing.assert_allclose(fr.render("none")[0], fr.full, atol=0)


def test_blocking_everything_leaves_full_minus_direct(fast):
    fr, layout, frame, _, tex = fast
    # an opaque gobo over the whole texture blocks every receiver point behind its plane ...
    fr.set_frame(frame, {"key": np.full_like(tex, 255)})
    vis = fr.gobo_visibility(0, frame, np.full_like(tex, 255))
    behind = vis < 1
    assert behind.sum() > 20
    # ... and a huge box around the light blocks every shadow ray
    c = KEY.L
    box_v = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float) * 0.3 + c
    box_f = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                      [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    fr.set_frame(None, hull=(box_v, box_f))
    img, _ = fr.render("hull")
    np.testing.assert_allclose(img, np.maximum(fr.full - fr.direct[0], 0), atol=1e-6)


def test_hull_mask_agrees_with_mesh_shadow(fast):
    fr, layout, frame, (v, f), _ = fast
    vis = fr.hull_visibility(v, f)[0]
    hits = fr.hits
    recv = receivers(layout)
    lit = sm.lit_mask(hits, KEY.L, recv)
    ref = sm.mesh_shadow(hits.points.reshape(-1, 3), KEY.L, v, f).reshape(lit.shape) & lit
    assert ref.sum() > 10
    # a pixel fully in (out of) the reference shadow at its centre is mostly dark (lit);
    # the sub-pixel rays only differ at the shadow's edge
    fast_mask = vis < 0.5
    assert np.mean((fast_mask == ref)[lit]) > 0.97
    assert np.abs(vis - (~ref))[lit].mean() < 0.03
    assert (vis[ref] < 1).all()  # the centre is in the shadow: some sub-pixel ray is too


def test_hull_mask_matches_exactly_with_one_ray(fast):
    fr0, layout, frame, (v, f), _ = fast
    fr = FastRenderer(CAM, layout, [KEY], TINY, supersample=1, static=(fr0.full, fr0.direct), indirect="none")
    vis = fr.hull_visibility(v, f)[0]
    lit = sm.lit_mask(fr.hits, KEY.L, receivers(layout)) & (fr.direct[0].sum(axis=2) > 0)
    ref = sm.mesh_shadow(fr.hits.points.reshape(-1, 3), KEY.L, v, f).reshape(lit.shape)
    assert np.mean((vis[lit] < 0.5) == ref[lit]) > 0.995


def test_soft_gobo_is_soft_and_deterministic(fast):
    fr, layout, frame, _, tex = fast
    fr.set_frame(frame, {"key": tex})
    a, _ = fr.render("canonical")
    b, _ = fr.render("canonical")
    np.testing.assert_array_equal(a, b)
    vis = fr.gobo_visibility(0, frame, tex)
    assert vis.min() < 0.05 and ((vis > 0.05) & (vis < 0.95)).sum() > 0  # edges are antialiased
    soft = LightSpec(position=KEY.position, name="key", radius=0.3, power=KEY.power)
    fs = FastRenderer(CAM, layout, [soft], TINY, static=(fr.full, fr.direct), light_samples=9, indirect="none")
    vs = fs.gobo_visibility(0, frame, tex)
    penumbra = lambda x: ((x > 0.05) & (x < 0.95)).sum()
    assert penumbra(vs) > 1.5 * penumbra(vis)
    np.testing.assert_array_equal(vs, fs.gobo_visibility(0, frame, tex))


def test_gobo_threshold_agrees_with_gobo_shadow(fast):
    fr0, layout, frame, _, tex = fast
    fr = FastRenderer(CAM, layout, [KEY], TINY, supersample=1, static=(fr0.full, fr0.direct), indirect="none")
    vis = fr.gobo_visibility(0, frame, tex)
    ok = fr.direct[0].sum(axis=2) > 0
    ref = sm.gobo_shadow(fr.hits.points.reshape(-1, 3), KEY.L, frame, tex, fr_distance(frame)).reshape(ok.shape)
    assert np.mean((vis[ok] <= 0.5) == ref[ok]) > 0.995


def fr_distance(frame):
    from studio.render.gobo import gobo_distance

    return gobo_distance(frame, KEY.L)


def test_sampling_helpers():
    offs = subpixel_offsets(2, 0, (3, 4))
    assert len(offs) == 4 and all(o.shape == (3, 4, 2) and np.all(np.abs(o) < 0.5) for o in offs)
    assert np.allclose(subpixel_offsets(1)[0], 0)
    p = light_points(LightSpec(position=(0, 0, 1), radius=0.2), 16)
    assert p.shape == (16, 2) and np.all(np.hypot(*p.T) <= 1 + 1e-9)
    assert light_points(LightSpec(position=(0, 0, 1)), 16).shape == (1, 2)


def test_indirect_bounce(fast):
    fr0, layout, frame, (v, f), tex = fast
    fr = FastRenderer(CAM, layout, [KEY], TINY, static=(fr0.full, fr0.direct))
    assert fr.indirect == "bounce" and fr.bounce is not None
    fr.set_frame(frame, {"key": np.zeros_like(tex)})
    np.testing.assert_allclose(fr.render("canonical")[0], fr.full, atol=1e-6)  # no shadow: nothing changes
    fr.set_frame(frame, {"key": tex})
    plain = fr0.compose([fr0.gobo_visibility(0, frame, tex)])
    bounced = fr.render("canonical")[0]
    assert np.all(bounced <= plain + 1e-6) and bounced.sum() < plain.sum()  # the shadow takes bounce light too
    # a box around the light blocks all of its light: the direct part and (most of) the bounce light
    c = KEY.L
    box_v = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float) * 0.3 + c
    box_f = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                      [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    clean = FastRenderer(CAM, layout, [KEY], TINY, static_samples=32)  # less noise in the bounce light
    clean.set_frame(None, hull=(box_v, box_f))
    dark = clean.render("hull")[0]
    bounce_light = clean.full - clean.direct[0]
    assert dark.sum() < 0.2 * bounce_light.sum()
    with pytest.raises(Exception):
        FastRenderer(CAM, layout, [KEY], TINY, static=(fr0.full, fr0.direct), indirect="scale")


def test_cycles_gobo_texture_follows_updates(fast):
    """A gobo's new texture reaches Cycles (persistent data kept the first one: the reference renders
    of every later frame had the first frame's shadow)."""
    from studio.render.scene import ShadowScene

    _, layout, frame, _, tex = fast
    ss = ShadowScene(CAM, layout, [KEY], samples=1, denoise=False)
    none, _ = ss.render("none")
    ss.set_frame(frame, {"key": tex})
    shadowed, _ = ss.render("canonical")
    ss.set_frame(frame, {"key": np.zeros_like(tex)})
    cleared, _ = ss.render("canonical")
    assert np.abs(shadowed - none).sum() > 1
    np.testing.assert_allclose(cleared, none, atol=1e-6)
