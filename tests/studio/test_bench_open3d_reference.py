"""open3d's ``carve_silhouette`` on our grid agrees with our corner-sampling carver."""

import numpy as np

from recon.bounds import frustum_bounds
from recon.carve import carve
from recon.grid import Grid
from recon.raster import rasterize_silhouette
from reports.metrics import iou
from studio.bench.open3d_reference import open3d_carve
from tests.recon.shapes import capsule_person, ring_cameras


def test_corner_sampling_agrees_with_open3d():
    v, f = capsule_person()
    cams = ring_cameras(8, jitter=0.5, image_size=(320, 240))
    masks = [rasterize_silhouette(v, f, c) for c in cams]
    grid = Grid.from_box(*frustum_bounds(cams, masks), 48)
    ours = carve(cams, masks, grid, sample="corners").occupancy
    assert iou(ours, open3d_carve(cams, masks, grid), axes=None) >= 0.98
    assert np.all(ours >= carve(cams, masks, grid).occupancy)  # conservative: contains the centre hull
