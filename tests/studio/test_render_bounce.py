"""The bounce light a shadow takes away: form factors against the analytic point-to-square one."""

import numpy as np
import pytest

from studio.render.bounce import facing, form_factors, sample_patches
from studio.render.layout import Receiver


def _quad(z, half, rid=1, color=(0.5, 0.5, 0.5)):
    v = np.array([[-half, -half, z], [half, -half, z], [half, half, z], [-half, half, z]], float)
    return Receiver(f"quad{rid}", rid, v, np.array([[0, 1, 2], [0, 2, 3]]), color)


def _scene(recvs):
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    for r in recvs:
        scene.add_triangles(o3d.core.Tensor(r.vertices.astype(np.float32)), o3d.core.Tensor(r.faces.astype(np.uint32)))
    return scene


def _square_from_centre(a: float, h: float) -> float:
    """Form factor from a point to a parallel a x a square centred h above it (four corner rectangles)."""
    s = a / 2 / h
    corner = (s / np.sqrt(1 + s * s) * np.arctan(s / np.sqrt(1 + s * s))) * 2 / (2 * np.pi)
    return 4 * corner


def test_form_factors_sum_to_the_analytic_point_to_square_value():
    ceiling = _quad(1.0, 1.0)
    q, n, area, albedo = sample_patches([ceiling], 4000, seed=1)
    assert area.sum() == pytest.approx(4.0) and np.allclose(albedo, 0.5)
    n = facing(n, q, (0, 0, 0))                       # the side facing the point below
    x, nx = np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]])
    f = form_factors(x, nx, q, n, area, _scene([ceiling]))
    assert f.sum() == pytest.approx(_square_from_centre(2.0, 1.0), rel=0.02)  # 0.554


def test_a_receiver_between_blocks_the_exchange_and_a_back_face_gives_nothing():
    ceiling, blocker = _quad(1.0, 1.0), _quad(0.5, 3.0, rid=2)
    q, n, area, _ = sample_patches([ceiling], 500)
    x, nx = np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]])
    assert not form_factors(x, nx, q, facing(n, q, (0, 0, 0)), area, _scene([ceiling, blocker])).any()
    assert not form_factors(x, -nx, q, facing(n, q, (0, 0, 0)), area, _scene([ceiling])).any()


def test_cosine_directions_are_cosine_weighted_unit_vectors():
    from studio.render.bounce import cosine_directions

    n = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    d = cosine_directions(n, 1024, np.random.default_rng(0))
    assert d.shape == (2, 1024, 3) and np.allclose(np.linalg.norm(d, axis=2), 1)
    cos = np.einsum("nkc,nc->nk", d, n)
    assert cos.min() >= 0 and np.allclose(cos.mean(axis=1), 2 / 3, atol=0.01)  # E[cos] of a cosine lobe


def test_near_rays_and_far_patches_add_up_to_the_whole_form_factor():
    """The first bounce's split (studio.render.bounce.NEAR): cosine rays to what is nearer than NEAR,
    patches for the rest; together they are the point's form factor to a 2 m ceiling 0.3 m above it."""
    from studio.render.bounce import NEAR, cosine_directions

    h = 0.3
    ceiling = _quad(h, 1.0)
    n = np.array([[0.0, 0.0, 1.0]])
    d = cosine_directions(n, 4096, np.random.default_rng(2))[0]
    t = h / d[:, 2]
    xy = t[:, None] * d[:, :2]
    near = np.mean((t < NEAR) & (np.abs(xy) <= 1.0).all(axis=1))
    q, nq, area, _ = sample_patches([ceiling], 6000, seed=3)
    far = form_factors(np.zeros((1, 3)), n, q, facing(nq, q, (0, 0, 0)), area, _scene([ceiling]), beyond=NEAR).sum()
    assert near == pytest.approx(1 - (h / NEAR) ** 2, abs=0.02)  # cos > h / NEAR
    assert near + far == pytest.approx(_square_from_centre(2.0, h), rel=0.03)
