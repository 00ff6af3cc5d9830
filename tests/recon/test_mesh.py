"""Meshing: marching cubes in world coordinates, largest component, smoothing, decimation, PLY."""

import numpy as np
import pytest

from recon.grid import Grid
from recon.mesh import hull_mesh, largest_component, marching_cubes, ply_bytes, read_ply, write_ply


@pytest.fixture
def ball():
    grid = Grid.from_box([-0.6] * 3, [0.6] * 3, voxel_size=0.02)
    c = grid.centers(np.argwhere(np.ones(grid.dims, bool))).reshape(*grid.dims, 3)
    return grid, np.linalg.norm(c - [0.05, 0, 0], axis=-1) < 0.4, c


def test_marching_cubes_is_in_world_coordinates(ball):
    grid, occ, _ = ball
    m = marching_cubes(occ, grid)
    assert np.allclose(m.vertices.min(0), [-0.35, -0.4, -0.4], atol=0.02)
    assert m.volume() == pytest.approx(4 / 3 * np.pi * 0.4 ** 3, rel=0.02)


def test_largest_component_drops_blobs(ball):
    grid, occ, c = ball
    blob = np.linalg.norm(c - [0.5, 0.5, 0.5], axis=-1) < 0.06
    kept = largest_component(occ | blob)
    assert np.array_equal(kept, occ)


def test_smoothing_keeps_volume_and_decimation_meets_budget(ball, tmp_path):
    grid, occ, _ = ball
    m = hull_mesh(occ, grid, smooth=10, budget=1500)
    assert m.n_faces <= 1500
    assert m.volume() == pytest.approx(4 / 3 * np.pi * 0.4 ** 3, rel=0.03)
    back = read_ply(write_ply(tmp_path / "m.ply", m))
    assert np.allclose(back.vertices, m.vertices) and np.array_equal(back.faces, m.faces)


def test_ply_bytes_round_trip_through_trimesh(tmp_path):
    import trimesh

    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    f = np.array([[0, 1, 2], [0, 1, 3], [1, 2, 3], [0, 2, 3]])
    (tmp_path / "t.ply").write_bytes(ply_bytes(v, f))
    mesh = trimesh.load(tmp_path / "t.ply", process=False)
    np.testing.assert_allclose(mesh.vertices, v)
    np.testing.assert_array_equal(mesh.faces, f)


def test_read_ply_names_a_bad_file(tmp_path):
    from calib.errors import InputError

    bad = tmp_path / "bad.ply"
    bad.write_text("garbage")
    with pytest.raises(InputError, match=f"{bad}: "):
        read_ply(bad)


def test_read_ply_reads_other_layouts_through_trimesh_and_refuses_a_truncated_file(tmp_path):
    import trimesh

    from calib.errors import InputError

    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    f = np.array([[0, 1, 2], [0, 1, 3], [1, 2, 3], [0, 2, 3]])
    trimesh.Trimesh(v, f, process=False).export(tmp_path / "ascii.ply", encoding="ascii")
    back = read_ply(tmp_path / "ascii.ply")
    assert np.allclose(back.vertices, v) and np.array_equal(back.faces, f)
    (tmp_path / "cut.ply").write_bytes(ply_bytes(v, f)[:-5])
    with pytest.raises(InputError, match="truncated"):
        read_ply(tmp_path / "cut.ply")
