"""Carving against analytic shapes: volume, re-projection, outside-image policy, distortion.

(Agreement with open3d: tests/studio/test_bench_open3d_reference.py.)"""

import numpy as np
import pytest

from calib.camera import Camera
from recon.bounds import frustum_bounds
from recon.carve import carve
from recon.grid import Grid
from recon.mesh import hull_mesh
from recon.raster import rasterize_silhouette
from reports.metrics import iou
from tests.recon.shapes import capsule_person, ring_cameras, sphere, sphere_cameras


@pytest.fixture(scope="module")
def person():
    v, f = capsule_person()
    cams = ring_cameras(8, jitter=0.5, image_size=(320, 240))
    return v, f, cams, [rasterize_silhouette(v, f, c) for c in cams]


def test_sphere_volume_at_128():
    v, f = sphere(0.5, subdivisions=5)
    cams = sphere_cameras(20)
    masks = [rasterize_silhouette(v, f, c) for c in cams]
    grid = Grid.from_box(*frustum_bounds(cams, masks), 128)
    hull = carve(cams, masks, grid)
    assert max(grid.dims) >= 120
    assert hull.volume == pytest.approx(4 / 3 * np.pi * 0.5 ** 3, rel=0.03)


def test_bounds_contain_the_subject_tightly(person):
    v, f, cams, masks = person
    lo, hi = frustum_bounds(cams, masks)
    assert np.all(lo <= v.min(0)) and np.all(hi >= v.max(0))
    assert np.all(hi - lo < (v.max(0) - v.min(0)) + 0.25)


def test_hull_reprojects_onto_every_mask(person):
    v, f, cams, masks = person
    grid = Grid.from_box(*frustum_bounds(cams, masks), 96)
    mesh = hull_mesh(carve(cams, masks, grid).occupancy, grid)
    for cam, m in zip(cams, masks):
        assert iou(rasterize_silhouette(mesh.vertices, mesh.faces, cam), m) >= 0.97, cam.name


def test_coarse_to_fine_equals_dense_carving(person):
    v, f, cams, masks = person
    grid = Grid.from_box(*frustum_bounds(cams, masks), 40)
    hull = carve(cams, masks, grid)
    centres = grid.centers(np.argwhere(np.ones(grid.dims, bool)))
    dense = np.ones(len(centres), bool)
    for cam, m in zip(cams, masks):
        uv = np.floor(cam.project(centres) + 0.5).astype(int)
        ok = cam.in_image(uv)
        hit = np.ones(len(centres), bool)
        hit[ok] = m[uv[ok, 1], uv[ok, 0]]
        dense &= hit
    assert np.array_equal(hull.occupancy.ravel(), dense)
    assert hull.cells_tested < 0.5 * grid.n_voxels * len(cams)


def test_partly_seen_subject_is_kept_unless_asked(person):
    v, f, cams, masks = person
    close = Camera.look_at([1.2, 0, 1.5], [0, 0, 1.5], fov_deg=40, image_size=(320, 240), name="close")
    cams2, masks2 = cams + [close], masks + [rasterize_silhouette(v, f, close)]
    assert masks2[-1][-1].any()  # the legs leave its frame
    grid = Grid.from_box(*frustum_bounds(cams, masks), 48)
    full = carve(cams, masks, grid).n_voxels
    assert carve(cams2, masks2, grid, outside="keep").n_voxels > 0.95 * full
    assert carve(cams2, masks2, grid, outside="carve").n_voxels < 0.6 * full


def test_distorted_cameras(person):
    v, f, cams, _ = person
    dist = np.array([-0.25, 0.08, 0.001, -0.001, 0.0])
    dcams = [c.replace(dist=dist) for c in cams]
    masks = [rasterize_silhouette(v, f, c) for c in dcams]
    grid = Grid.from_box(*frustum_bounds(dcams, masks), 64)
    ref = carve(cams, [rasterize_silhouette(v, f, c) for c in cams], grid)
    assert iou(carve(dcams, masks, grid).occupancy, ref.occupancy, axes=None) > 0.95


def test_floor_clips_the_hull(person):
    from calib.plane import Plane

    v, f, cams, masks = person
    grid = Grid.from_box(*frustum_bounds(cams, masks), 48)
    hull = carve(cams, masks, grid, floor=Plane.floor())
    assert hull.points()[:, 2].min() >= 0
    assert hull.n_voxels > 0.9 * carve(cams, masks, grid).n_voxels


def _dense_corner_rule(cams, masks, grid, keep):
    """Voxels with, in every camera, a corner whose 2 x 2 bilinear pixels touch the mask (or leave the image, with keep)."""
    nx, ny, nz = grid.dims
    idx = np.stack(np.meshgrid(np.arange(nx + 1), np.arange(ny + 1), np.arange(nz + 1), indexing="ij"), -1)
    corners = grid.origin + idx.reshape(-1, 3) * grid.voxel_size
    kept = np.ones(grid.dims, bool)
    for cam, m in zip(cams, masks):
        uv, z = cam.project_with_depth(corners)
        assert np.all(z > 0)
        i, j = np.floor(uv[:, 0]).astype(int), np.floor(uv[:, 1]).astype(int)
        hit = np.zeros(len(corners), bool)
        for di in (0, 1):
            for dj in (0, 1):
                ii, jj = i + di, j + dj
                inside = (ii >= 0) & (ii < cam.width) & (jj >= 0) & (jj < cam.height)
                hit[inside] |= m[jj[inside], ii[inside]]
                hit |= keep & ~inside
        h = hit.reshape(nx + 1, ny + 1, nz + 1)
        any_corner = np.zeros(grid.dims, bool)
        for a in (0, 1):
            for b in (0, 1):
                for c in (0, 1):
                    any_corner |= h[a:a + nx, b:b + ny, c:c + nz]
        kept &= any_corner
    return kept


@pytest.mark.parametrize("outside", ["keep", "carve"])
def test_corner_hull_contains_the_dense_corner_rule(person, outside):
    v, f, cams, masks = person
    close = Camera.look_at([1.2, 0, 1.5], [0, 0, 1.5], fov_deg=40, image_size=(320, 240), name="close")
    cams2, masks2 = cams + [close], masks + [rasterize_silhouette(v, f, close)]  # the legs leave its frame
    grid = Grid.from_box(*frustum_bounds(cams, masks), 33)
    ref = _dense_corner_rule(cams2, masks2, grid, outside == "keep")
    ours = carve(cams2, masks2, grid, outside=outside, sample="corners").occupancy
    assert ref.sum() > 500
    assert np.all(ours >= ref)  # conservative: no voxel the corner rule keeps is carved
    assert ours.sum() <= 1.3 * ref.sum()  # and not much more


def test_drop_unseen_clears_what_no_camera_sees():
    from recon.carve import Hull, drop_unseen
    from recon.grid import Grid

    grid = Grid.from_box([-0.5, -0.5, -0.5], [0.5, 0.5, 3.5], voxel_size=0.05)
    occ = np.zeros(grid.dims, bool)
    centres = grid.centers(np.argwhere(np.ones(grid.dims, bool))).reshape(*grid.dims, 3)
    occ[np.linalg.norm(centres - [0, 0, 0], axis=-1) < 0.3] = True   # seen by both cameras
    occ[np.linalg.norm(centres - [0, 0, 3.0], axis=-1) < 0.3] = True  # above both images
    cams = [Camera.look_at((3.0, 0, 0), (0, 0, 0), image_size=(160, 120), fov_deg=30, name="a"),
            Camera.look_at((0, 3.0, 0), (0, 0, 0), image_size=(160, 120), fov_deg=30, name="b")]
    hull = Hull(occ.copy(), grid, ["a", "b"])
    dropped = drop_unseen(hull, cams)
    high = centres[..., 2] > 2.0
    assert dropped == int((occ & high).sum()) > 0
    assert not (hull.occupancy & high).any() and (hull.occupancy == (occ & ~high)).all()
    assert drop_unseen(hull, cams) == 0  # nothing left to drop: the probe passes
