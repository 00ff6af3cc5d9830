"""g and h from a hull, the floor estimate, and the output-driven resolution."""

import numpy as np
import pytest

from calib.plane import Plane
from recon.resolution import choose_resolution
from tests.recon.shapes import capsule_person, ring_cameras
from recon.subject import contact_point, estimate_floor, mesh_root, ring_up, subject_root


def boxes_test(boxes):
    """(N, 3) world -> inside any of the axis-aligned (lo, hi) boxes."""
    def inside(p):
        return np.any([np.all((p >= lo) & (p <= hi), axis=1) for lo, hi in boxes], axis=0)
    return inside


def box_samples(boxes, step=0.01):
    """(N, 3) world: a grid of points inside the boxes (like voxel centres)."""
    out = []
    for lo, hi in boxes:
        axes = [np.arange(a + step / 2, b, step) for a, b in zip(lo, hi)]
        out.append(np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3))
    return np.concatenate(out)


def test_root_and_height_of_a_person():
    v, f = capsule_person(height=1.8, g=(0.3, -0.2), stride=0.0)
    g, h = subject_root(v, Plane.floor())
    assert h == pytest.approx(1.8, abs=1e-6)
    assert np.allclose(g, [0.3, -0.2, 0.0], atol=0.02)


def test_contact_is_the_footprint_of_the_band_above_the_lowest_point():
    # a big sole and a small one on the floor, and a foot lifted by 8 cm (above the 5 cm band)
    big = (np.array([0.0, 0.0, 0.0]), np.array([0.3, 0.1, 0.1]))
    small = (np.array([1.0, 0.0, 0.0]), np.array([1.1, 0.1, 0.1]))
    lifted = (np.array([-1.0, 0.0, 0.08]), np.array([-0.7, 0.1, 0.2]))
    boxes = [big, small, lifted]
    g = contact_point(box_samples(boxes), Plane.floor(), boxes_test(boxes), cell=0.01)
    expect = (0.03 * 0.15 + 0.01 * 1.05) / 0.04  # area-weighted x of the two soles
    assert g[0] == pytest.approx(expect, abs=0.005) and g[1] == pytest.approx(0.05, abs=0.003) and g[2] == 0
    # the whole subject floating 5 cm up: the slab starts at its own lowest point
    up = [(lo + [0, 0, 0.05], hi + [0, 0, 0.05]) for lo, hi in [big, lifted]]
    g = contact_point(box_samples(up), Plane.floor(), boxes_test(up), cell=0.01)
    assert g[0] == pytest.approx(0.15, abs=0.005)


def box_mesh(lo, hi):
    import trimesh

    b = trimesh.creation.box(bounds=np.array([lo, hi], float))
    return np.asarray(b.vertices), np.asarray(b.faces)


def merge(*meshes):
    vs, fs, n = [], [], 0
    for v, f in meshes:
        vs.append(v)
        fs.append(f + n)
        n += len(v)
    return np.concatenate(vs), np.concatenate(fs)


def test_mesh_root_is_the_area_centroid_of_the_contact_footprint():
    # two soles in the band (one flat on the floor, one 3 cm up, sloping out of it) and a foot 10 cm up
    v, f = merge(box_mesh([0.0, 0.0, 0.0], [0.3, 0.1, 0.08]), box_mesh([1.0, 0.0, 0.03], [1.1, 0.2, 0.1]),
                 box_mesh([-1.0, 0.0, 0.10], [-0.7, 0.1, 0.2]))
    g, h = mesh_root(v, f, Plane.floor())
    expect_x = (0.03 * 0.15 + 0.02 * 1.05) / 0.05
    expect_y = (0.03 * 0.05 + 0.02 * 0.10) / 0.05
    assert g == pytest.approx([expect_x, expect_y, 0.0], abs=0.004)
    assert h == pytest.approx(0.2)
    # a thin plate wholly in the band: seen from above its top and bottom overlap, and must add up, not
    # cancel (a single cv2.fillPoly call would leave only its outline, and g would move to the box)
    v2, f2 = merge(box_mesh([0.0, 0.0, 0.0], [0.3, 0.3, 0.03]), box_mesh([1.0, 0.0, 0.0], [1.1, 0.1, 0.08]))
    g2, _ = mesh_root(v2, f2, Plane.floor())
    assert g2 == pytest.approx([(0.09 * 0.15 + 0.01 * 1.05) / 0.10, (0.09 * 0.15 + 0.01 * 0.05) / 0.10, 0.0], abs=0.004)
    # on a raised floor the band starts at the mesh's own lowest point, 0.5 m up
    g, _ = mesh_root(v + [0, 0, 0.5], f, Plane(np.array([0.0, 0.0, 1.0]), 0.5))
    assert g == pytest.approx([expect_x, expect_y, 0.5], abs=0.004)


def test_floor_estimate_from_a_tilted_ring():
    cams = ring_cameras(8, height=1.5, target=(0, 0, 1.0))
    lowest = np.array([[0.1, 0.0, 0.02], [0.0, 0.1, -0.01], [0.0, 0.0, 0.0], [0.2, 0.1, 0.01]])
    est = estimate_floor(lowest, cams)
    assert np.allclose(est.plane.normal, [0, 0, 1], atol=1e-6)
    assert -0.01 <= est.plane.offset <= 0.0
    assert "floor estimated" in est.how
    up, how = ring_up(ring_cameras(6, jitter=0.5))  # uneven heights: the level x axes still give up
    assert np.allclose(up, [0, 0, 1], atol=1e-6) and "x axes" in how
    up, how = ring_up(cams[:1])
    assert up[2] > 0.9 and "image-up" in how


def test_resolution_follows_the_finest_output():
    cams = ring_cameras(4, radius=4.0, image_size=(640, 480))
    center = np.array([0, 0, 0.9])
    coarse = choose_resolution(center, 1.8, 64, 1.3, [], cams)
    fine = choose_resolution(center, 1.8, 512, 1.3, [], cams)
    assert coarse.voxel_size == pytest.approx(1.3 * 1.8 / 64)
    assert fine.voxel_size == pytest.approx(fine.input_pixel)  # no finer than the masks
    assert "texel" in coarse.reason
    assert fine.triangle_budget(2.0) > coarse.triangle_budget(2.0)
