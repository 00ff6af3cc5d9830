"""Sub-voxel surface placement from the silhouettes' signed distances, against an analytic sphere."""

import numpy as np
import pytest

from recon.bounds import frustum_bounds
from recon.carve import carve
from recon.grid import Grid
from recon.mesh import marching_cubes
from recon.raster import rasterize_silhouette
from tests.recon.shapes import sphere, sphere_cameras
from recon.surface import SilhouetteDistance, surface_field

R = 0.5


@pytest.fixture(scope="module")
def carved():
    v, f = sphere(R, subdivisions=5)
    cams = sphere_cameras(20)
    masks = [rasterize_silhouette(v, f, c) for c in cams]
    grid = Grid.from_box(*frustum_bounds(cams, masks), 32)
    return cams, masks, grid, carve(cams, masks, grid).occupancy


def test_distance_is_metric_near_the_sphere(carved):
    cams, masks, _, _ = carved
    dist = SilhouetteDistance(cams, masks)
    d = np.array([[0, 0, 1.0], [0, 1.0, 0], [1.0, 0, 0]])
    for r in (0.45, 0.5, 0.55):
        # with 20 cameras around a sphere, the nearest silhouette cone is about as far as the sphere
        np.testing.assert_allclose(dist(r * d), R - r, atol=0.006)


def test_surface_lies_on_the_sphere_within_the_voxels(carved):
    cams, masks, grid, occ = carved
    field = surface_field(occ, grid, SilhouetteDistance(cams, masks))
    assert np.all((field > 0) == occ)  # the carving's topology is kept
    assert np.abs(field).max() <= grid.voxel_size * (1 + 1e-6)
    plain = marching_cubes(occ, grid)
    fine = marching_cubes(occ, grid, SilhouetteDistance(cams, masks))
    err = [np.abs(np.linalg.norm(m.vertices, axis=1) - R) for m in (plain, fine)]
    # a 32^3 grid: voxels of 3.3 cm. Halfway placement is off by 5.8 mm on average (measured),
    # the distances by 1.3 mm; the worst are where a sign had to follow the carving.
    assert err[1].mean() < 0.25 * err[0].mean()
    assert np.percentile(err[1], 99) < 0.25 * grid.voxel_size
