"""The continuous hull test: sub-pixel silhouette edges, the floor, and the chosen pieces."""

import numpy as np

from calib.plane import Plane
from recon.grid import Grid
from recon.pointtest import HullTest
from recon.raster import rasterize_silhouette
from tests.recon.shapes import ring_cameras, sphere


def test_sphere_edge_is_found_within_a_fraction_of_a_pixel():
    v, f = sphere(0.4, (0, 0, 0.9), subdivisions=5)
    cams = ring_cameras(8, image_size=(320, 240))
    test = HullTest(cams, [rasterize_silhouette(v, f, c) for c in cams])
    # along a horizontal ray from the centre, the hull of 8 cameras ends between r and r / cos(pi / 8)
    r = np.linspace(0.3, 0.5, 2001)
    d = np.array([np.cos(0.1), np.sin(0.1), 0.0])
    inside = test(np.array([0, 0, 0.9]) + r[:, None] * d)
    edge = r[np.flatnonzero(inside)[-1]]
    pixel = 3.0 * 0.4 / cams[0].K[0, 0] * 2  # two pixels' footprint at the sphere
    assert 0.4 - pixel < edge < 0.4 / np.cos(np.pi / 8) + pixel
    assert inside[0] and not inside[-1]


def test_floor_and_pieces_limit_the_test():
    v, f = sphere(0.3, (0, 0, 0.2))
    cams = ring_cameras(4, image_size=(160, 120), target=(0, 0, 0.2))
    masks = [rasterize_silhouette(v, f, c) for c in cams]
    grid = Grid.from_box([-0.4, -0.4, -0.2], [0.4, 0.4, 0.6], voxel_size=0.05)
    occ = np.zeros(grid.dims, bool)
    occ[:, : grid.dims[1] // 2] = True  # only the y < 0 half is "chosen"
    test = HullTest(cams, masks, floor=Plane.floor(), occupancy=occ, grid=grid)
    pts = np.array([[0, -0.1, 0.2], [0, -0.1, -0.05], [0, 0.2, 0.2]])
    assert test(pts).tolist() == [True, False, False]
