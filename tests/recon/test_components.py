"""Pieces of a hull: a part floating free of the body is kept, a piece no silhouette needs is dropped."""

import numpy as np

from calib.camera import Camera
from recon.components import MIN_VOXELS, supported_pieces, surface
from recon.grid import Grid


def balls(grid, spheres):
    """(nx, ny, nz) bool: voxel centres inside any of the (center, radius) spheres."""
    idx = np.argwhere(np.ones(grid.dims, bool))
    p = grid.centers(idx)
    inside = np.zeros(len(p), bool)
    for c, r in spheres:
        inside |= np.linalg.norm(p - np.asarray(c), axis=1) <= r
    return inside.reshape(grid.dims)


def test_hidden_piece_is_dropped_and_visible_one_kept():
    grid = Grid.from_box([-0.8, -0.8, -0.4], [0.8, 0.8, 0.4], voxel_size=0.02)
    body, hidden, side = ((0, 0, 0), 0.3), ((0.55, 0, 0), 0.06), ((0, 0.55, 0), 0.06)
    occ = balls(grid, [body, hidden, side])
    # two cameras on the x axis, facing each other: the hidden ball is inside the body's
    # projection in both, the side ball is seen beside it
    cams = [Camera.look_at((3.0, 0, 0), (0, 0, 0), image_size=(320, 240), fov_deg=40, name="front"),
            Camera.look_at((-3.0, 0, 0), (0, 0, 0), image_size=(320, 240), fov_deg=40, name="back")]
    pieces = supported_pieces(occ, grid, cams)
    assert len(pieces.sizes) == 3 and pieces.kept == [True, True, False]
    kept = pieces.occupancy
    assert kept[tuple(grid.index_of([(0, 0.55, 0)])[0])] and not kept[tuple(grid.index_of([(0.55, 0, 0)])[0])]
    assert pieces.dropped_voxels == int(balls(grid, [hidden]).sum())


def test_crumbs_are_dropped_and_one_piece_is_kept_whole():
    grid = Grid.from_box([-0.5, -0.5, -0.5], [0.5, 0.5, 0.5], voxel_size=0.02)
    occ = balls(grid, [((0, 0, 0), 0.3)])
    occ[1, 1, 1] = True  # a one-voxel crumb
    cam = Camera.look_at((3.0, 0, 0), (0, 0, 0), image_size=(160, 120), fov_deg=40)
    pieces = supported_pieces(occ, grid, [cam])
    assert pieces.kept == [True] and pieces.crumbs == 1 < MIN_VOXELS
    assert pieces.occupancy.sum() == occ.sum() - 1


def test_surface_of_a_box():
    occ = np.zeros((6, 6, 6), bool)
    occ[1:5, 1:5, 1:5] = True
    assert surface(occ).sum() == 4 ** 3 - 2 ** 3


def test_a_piece_only_outside_an_image_is_not_supported_by_that_camera():
    """A slab that one camera sees nowhere (it lies outside its image) gets no support from it:
    with ``outside="keep"`` such a phantom would otherwise count as seen by nobody else."""
    grid = Grid.from_box([-0.8, -0.8, -0.4], [0.8, 0.8, 2.4], voxel_size=0.02)
    body, phantom = ((0, 0, 0), 0.3), ((0, 0, 2.0), 0.25)
    occ = balls(grid, [body, phantom])
    # a narrow camera that sees the body only; the phantom projects above its image
    cams = [Camera.look_at((3.0, 0, 0), (0, 0, 0), image_size=(160, 120), fov_deg=20, name="narrow")]
    assert not cams[0].in_image(cams[0].project(np.array([[0.0, 0.0, 2.0]])))[0]
    pieces = supported_pieces(occ, grid, cams)
    assert pieces.kept == [True, False]
