"""Scene-space shadow masks: the gobo's shadow and the mesh's own shadow agree."""

import numpy as np
import pytest

from calib.camera import Camera
from calib.virtual import CanonicalFrame
from recon.shadow import canonical_shadow
from reports.metrics import iou
from studio.bench import standins
from studio.render import contact, shadow_masks as sm
from studio.render.gobo import gobo_distance
from studio.render.layout import FLOOR_ID, BUNNY_ID, BunnyPlacement, Layout, Wall, receivers

G, H = np.zeros(3), 1.75
LIGHT = np.array([-1.5, -1.2, 3.5])


def sphere_layout():
    """A corner whose first wall, the floor and the bunny all catch the sphere's shadow edge."""
    d = -LIGHT[:2] / np.linalg.norm(LIGHT[:2])
    p = np.array([-d[1], d[0]])
    c = 1.1 * d
    walls = (Wall(tuple(c - 2 * p), tuple(c + p)), Wall(tuple(c + p), tuple(c + p - 3 * d)))
    return Layout(walls=walls, bunny=BunnyPlacement(tuple(0.55 * d + 0.7 * p), height=0.5))


@pytest.fixture(scope="module")
def sphere_masks():
    cam = Camera.look_at([1.2, -5.0, 1.7], [0.6, 0.6, 0.6], image_size=(160, 120), fov_deg=60)
    recv = receivers(sphere_layout())
    frame = CanonicalFrame(G, H, n=128)
    v, f = standins.sphere_subject(G, H)
    tex = canonical_shadow(v, f, frame, LIGHT)
    hits = sm.cast_receivers(cam, recv)
    lit = sm.lit_mask(hits, LIGHT, recv)
    pts = hits.points.reshape(-1, 3)
    mesh = sm.mesh_shadow(pts, LIGHT, v, f).reshape(lit.shape)
    gobo = sm.gobo_shadow(pts, LIGHT, frame, tex, gobo_distance(frame, LIGHT)).reshape(lit.shape)
    return hits, lit, mesh, gobo


@pytest.mark.parametrize("rid", [FLOOR_ID, BUNNY_ID, BUNNY_ID + 1])
def test_sphere_gobo_and_mesh_shadows_agree(sphere_masks, rid):
    hits, lit, mesh, gobo = sphere_masks
    where = lit & (hits.rid == rid)
    # the shadow's edge crosses this receiver: some lit pixels are shadowed, some are not
    assert 0 < np.count_nonzero(mesh & where) < np.count_nonzero(where)
    assert iou(mesh, gobo, where=where) >= 0.97


def test_receivers_hit_and_lit(sphere_masks):
    hits, lit, _, _ = sphere_masks
    assert set(np.unique(hits.rid)) >= {FLOOR_ID, BUNNY_ID, BUNNY_ID + 1, BUNNY_ID + 2}
    assert lit.any() and not lit[~hits.valid].any()
    # the bunny shadows part of the floor by itself: lit floor < visible floor
    floor = hits.rid == FLOOR_ID
    assert np.count_nonzero(lit & floor) < np.count_nonzero(floor)


@pytest.mark.parametrize("light", [(-1.5, -1.2, 3.5), (2.5, 1.0, 2.2), (0.5, -3.0, 1.5)])
def test_contact_shadow_reaches_the_feet(light):
    """Floor within 2 cm of the soles: the gobo darkens (nearly) all that the mesh does.

    The misses lie within half a texel of the silhouette's edge (0.9 cm on the
    canonical plane at N = 256), which the 2 cm ring straddles; we ask for 85 %.
    """
    L = np.asarray(light, float)
    g = np.array([0.3, -0.2, 0.0])
    frame = CanonicalFrame(g, H, n=256)
    v, f = standins.standing_figure(g, H, facing_deg=30)
    tex = canonical_shadow(v, f, frame, L)
    ring = contact.floor_ring(v, f, reach=0.02)
    assert len(ring) > 1000
    true = sm.mesh_shadow(ring, L, v, f)
    assert true.mean() > 0.1  # the ring is partly in the mesh's own shadow
    gobo = sm.gobo_shadow(ring, L, frame, tex, gobo_distance(frame, L))
    assert contact.contact_coverage(true, gobo) >= 0.85
    assert iou(true, gobo, axes=None) >= 0.8  # (P,) ring points


def test_bilinear_samples_pixel_centres_and_is_zero_outside():
    img = np.arange(12, dtype=float).reshape(3, 4)
    uv = np.array([[0, 0], [3, 2], [1.5, 0.5], [-2, 0], [np.nan, 1]])
    np.testing.assert_allclose(sm.bilinear(img, uv), [0, 11, 3.5, 0, 0])
