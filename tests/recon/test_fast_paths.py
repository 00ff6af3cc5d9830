"""The hull stage's fast paths give what the plain ones give (`studio bench hull-stage` measures them).

Each fast path is checked against the slower reference it replaced: Taubin in numpy against
trimesh's, masked marching cubes against unmasked, the polytope's vertices against six linear
programs, the numpy span marks against the numba kernel, the lazily dilated pieces against a
full-grid maximum filter, the pinhole projection against ``Camera.project_with_depth``, cached
undistortion maps against fresh ones. All at tiny sizes.
"""

import numpy as np
import pytest

from calib.camera import Camera
from calib.errors import InputError
from calib.plane import Plane
from recon import bounds as bounds_mod
from recon import raster, undistort
from recon.carve import carve
from recon.components import _label, _unique
from recon.frame import HullOptions, reconstruct_frame
from recon.grid import Grid
from recon.mesh import _mixed_cubes, decimate, marching_cubes, taubin
from recon.pointtest import HullTest
from recon.raster import rasterize_silhouette
from recon.subject import slab_samples
from tests.recon.shapes import ring_cameras, sphere


@pytest.fixture(scope="module")
def ball():
    grid = Grid.from_box([-0.5] * 3, [0.5] * 3, voxel_size=0.04)
    c = grid.centers(np.argwhere(np.ones(grid.dims, bool))).reshape(*grid.dims, 3)
    return grid, np.linalg.norm(c - [0.03, 0, 0], axis=-1) < 0.35


def test_taubin_matches_trimesh(ball):
    import trimesh
    from trimesh import smoothing

    m = marching_cubes(*reversed(ball))
    ref = trimesh.Trimesh(m.vertices.copy(), m.faces, process=False)
    smoothing.filter_taubin(ref, lamb=0.5, nu=0.53, iterations=10)
    np.testing.assert_allclose(taubin(m, 10).vertices, ref.vertices, rtol=0, atol=1e-12)


def test_masked_marching_cubes_is_the_plain_one(ball):
    from skimage import measure

    grid, occ = ball
    vol = np.pad(occ.astype(np.float32), 1)
    vol[5:9, 5:9, 5:9] = 1.0  # a second, separate blob
    plain = measure.marching_cubes(vol, level=0.5)
    masked = measure.marching_cubes(vol, level=0.5, mask=_mixed_cubes(vol > 0.5))
    for a, b in zip(plain, masked):
        np.testing.assert_array_equal(a, b)


def test_decimation_keeps_the_ball(ball):
    grid, occ = ball
    m = taubin(marching_cubes(occ, grid), 10)
    d = decimate(m, m.n_faces // 3)
    assert d.n_faces <= m.n_faces // 3
    assert np.unique(d.faces).size == len(d.vertices)  # no unreferenced vertices
    assert d.volume() == pytest.approx(m.volume(), rel=0.01)
    assert d.volume() == pytest.approx(4 / 3 * np.pi * 0.35 ** 3, rel=0.03)
    assert decimate(m, m.n_faces) is m


def test_a_carved_sphere_has_a_sphere_volume():
    v, f = sphere(0.3, (0, 0, 0.9), subdivisions=4)
    cams = ring_cameras(8, image_size=(160, 120))
    masks = [rasterize_silhouette(v, f, c) for c in cams]
    r = reconstruct_frame(cams, masks, Plane([0, 0, 1], 0.0), HullOptions(resolution=48))
    # eight cameras in a ring: the hull is a bit more than the sphere, never less
    assert 4 / 3 * np.pi * 0.3 ** 3 * 0.97 < r.mesh.volume() < 4 / 3 * np.pi * 0.3 ** 3 * 1.25
    assert r.h == pytest.approx(1.2, abs=0.03)


def test_bounds_from_vertices_equal_six_linear_programs():
    v, f = sphere(0.3, (0.1, -0.2, 0.9))
    cams = ring_cameras(6, image_size=(160, 120))
    masks = [rasterize_silhouette(v, f, c) for c in cams]
    for floor in (None, Plane([0, 0, 1], 0.7)):
        fast = bounds_mod.frustum_bounds(cams, masks, floor)
        old = bounds_mod.MAX_ENUMERATED
        try:
            bounds_mod.MAX_ENUMERATED = 0
            slow = bounds_mod.frustum_bounds(cams, masks, floor)
        finally:
            bounds_mod.MAX_ENUMERATED = old
        np.testing.assert_allclose(fast, slow, atol=1e-7)
    with pytest.raises(InputError, match="do not intersect"):
        bounds_mod.frustum_bounds(cams, masks, Plane([0, 0, 1], 2.0))  # the floor above the frusta


def test_numpy_span_marks_equal_the_kernel():
    rng = np.random.default_rng(3)
    for trial in range(6):
        tris = rng.uniform(-10, 50, (400, 1, 2)) + rng.uniform(-12, 12, (400, 3, 2))
        if trial % 2:
            tris = np.round(tris)  # vertices and edges on pixel centres
        tris[::9, 2, 1] = tris[::9, 0, 1]  # horizontal edges
        tris[::13, 1] = tris[::13, 0]  # degenerate
        tris[::17, 0] = np.nan
        uv = tris.reshape(-1, 2)
        z = rng.uniform(-0.2, 1.0, len(uv))
        faces = np.arange(len(uv)).reshape(-1, 3)
        a = np.zeros((30, 41), np.int32)
        b = np.zeros((30, 41), np.int32)
        assert raster._span_marks_np(uv, z, faces, 0.0, a, 10 ** 9)
        raster._span_marks()(uv, z, faces, 0.0, b)
        np.testing.assert_array_equal(a, b)
    assert not raster._span_marks_np(uv, np.ones(len(uv)), faces, 0.0, a, 1)  # too many spans: kernel


def test_lazy_dilation_equals_the_full_grid_filter():
    from scipy import ndimage

    rng = np.random.default_rng(1)
    grid = Grid([0.0, 0.0, 0.0], 0.1, (9, 7, 5))
    occ = rng.random(grid.dims) < 0.05
    test = HullTest([], [], occupancy=occ, grid=grid)
    pts = rng.uniform(-0.3, 1.2, (4000, 3))
    near = np.pad(ndimage.maximum_filter(occ, size=3), 1)
    idx = np.clip(grid.index_of(pts) + 1, 0, np.array(near.shape) - 1)
    np.testing.assert_array_equal(test(pts), near[idx[:, 0], idx[:, 1], idx[:, 2]])


def test_pinhole_projection_matches_the_camera():
    cam = Camera.look_at([3, -2, 1.5], [0, 0, 1], image_size=(64, 48), fov_deg=50)
    pts = np.random.default_rng(2).uniform(-4, 4, (500, 3))
    uv, z = cam.project_with_depth(pts)
    u, v, zz = undistort.project_points(cam, pts)
    np.testing.assert_allclose(zz, z, atol=1e-12)
    front = z > 1e-12
    np.testing.assert_allclose(np.c_[u, v][front], uv[front], rtol=1e-9, atol=1e-9)
    assert np.isnan(u[~front]).all()


def test_undistortion_maps_are_cached_per_camera():
    cam = Camera.look_at([3, -2, 1.5], [0, 0, 1], image_size=(64, 48), fov_deg=50)
    bent = Camera(K=cam.K, R=cam.R, t=cam.t, image_size=cam.image_size, dist=np.array([0.1, 0, 0, 0, 0]),
                  name=cam.name)
    more = Camera(K=cam.K, R=cam.R, t=cam.t, image_size=cam.image_size, dist=np.array([0.2, 0, 0, 0, 0]),
                  name=cam.name)
    mask = np.zeros((48, 64), bool)
    mask[10:30, 20:40] = True
    undistort._MAPS.clear()
    fresh = [undistort.ideal_view(c, mask) for c in (bent, more)]
    again = [undistort.ideal_view(c, mask) for c in (bent, more)]
    assert len(undistort._MAPS) == 2
    for (c1, m1), (c2, m2) in zip(fresh, again):
        np.testing.assert_array_equal(m1, m2)
        assert c1.image_size == c2.image_size
    assert not np.array_equal(fresh[0][1], fresh[1][1]) or fresh[0][0].image_size != fresh[1][0].image_size


def test_labels_on_the_occupied_box_and_unique_by_marks():
    from scipy import ndimage

    rng = np.random.default_rng(4)
    occ = np.zeros((20, 18, 16), bool)
    occ[3:15, 4:12, 2:14] = rng.random((12, 8, 12)) < 0.3
    labels, sizes = _label(occ)
    ref, n = ndimage.label(occ, structure=np.ones((3, 3, 3), bool))
    assert len(sizes) == n and sorted(sizes.tolist(), reverse=True) == sizes.tolist()
    assert np.array_equal(labels > 0, occ) and np.array_equal(np.bincount(labels.ravel())[1:], sizes)
    keys = rng.integers(-50, 5000, 3000)
    np.testing.assert_array_equal(_unique(keys), np.unique(keys))
    np.testing.assert_array_equal(_unique(np.array([0, 10 ** 12, 5])), [0, 5, 10 ** 12])


def test_slab_columns_as_before():
    rng = np.random.default_rng(5)
    pts = rng.uniform([-0.3, -0.2, 0.0], [0.3, 0.2, 0.1], (300, 3))
    floor = Plane([0.1, 0.0, 1.0], 0.0)
    cols = slab_samples(pts, floor, 0.0, 0.06, 0.02)
    # the reference: np.unique(..., axis=0) of the cells and their neighbours
    from recon.subject import floor_axes

    axes = floor_axes(floor.normal)
    near = pts[floor.signed_distance(pts) <= 0.06 + 0.02]
    cells = np.floor(near @ axes.T / 0.02).astype(np.int64)
    ring = np.array([(i, j) for i in (-1, 0, 1) for j in (-1, 0, 1)])
    cells = np.unique((cells[:, None, :] + ring[None]).reshape(-1, 2), axis=0)
    assert cols.shape[0] == 4 * len(cells)
    sub = (np.array([(i, j) for i in range(2) for j in range(2)]) + 0.5) * 0.01
    uv = (cells[:, None, :] * 0.02 + sub[None]).reshape(-1, 2)
    np.testing.assert_allclose(cols[:, 0] - np.outer(cols[:, 0] @ floor.normal, floor.normal),
                               uv[:, 0, None] * axes[0] + uv[:, 1, None] * axes[1], atol=1e-12)


def test_carve_unchanged_by_the_fast_paths():
    v, f = sphere(0.3, (0, 0, 0.9))
    cams = ring_cameras(4, image_size=(96, 72))
    masks = [rasterize_silhouette(v, f, c) for c in cams]
    grid = Grid.from_box([-0.4, -0.4, 0.5], [0.4, 0.4, 1.3], 32)
    hull = carve(cams, masks, grid)
    assert 0.9 * 4 / 3 * np.pi * 0.3 ** 3 < hull.volume < 1.4 * 4 / 3 * np.pi * 0.3 ** 3
