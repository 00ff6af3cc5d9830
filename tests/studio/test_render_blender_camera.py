"""The OpenCV-to-Blender camera conversion: calib's projection and Cycles' pixels agree."""

import numpy as np
import pytest

from calib.camera import Camera
from calib.errors import InputError
from studio.render.blender_camera import blender_intrinsics

POINTS = np.array([[0, 0, 0.5], [0.8, 0.3, 1.0], [-0.7, -0.2, 0.1], [0.3, -0.9, 1.2]])


def _camera(fx, fy, cx, cy, size=(64, 48)):
    K = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1]], float)
    return Camera.look_at([3, -4, 2], [0, 0, 0.5], image_size=size).replace(K=K)


def test_intrinsics_centred_square_pixels_have_no_shift():
    p = blender_intrinsics(_camera(50, 50, 31.5, 23.5))
    assert p["shift_x"] == pytest.approx(0) and p["shift_y"] == pytest.approx(0)
    assert p["pixel_aspect_x"] == p["pixel_aspect_y"] == 1
    assert p["lens"] == pytest.approx(50 * 36 / 64)


def test_skewed_K_is_refused():
    cam = _camera(50, 50, 31.5, 23.5)
    with pytest.raises(InputError, match="skew"):
        blender_intrinsics(cam.replace(K=cam.K + np.array([[0, 2, 0], [0, 0, 0], [0, 0, 0]])))


@pytest.mark.parametrize("fx, fy, cx, cy", [(60, 75, 30.2, 26.7), (70, 56, 34.9, 20.1)])
def test_round_trip_through_blender(fx, fy, cx, cy):
    import bpy

    from studio.render import bpyutil
    from studio.render.blender_camera import apply_camera, camera_from_blender

    cam = _camera(fx, fy, cx, cy)
    scene = bpyutil.new_scene()
    obj = bpyutil.link(scene, bpy.data.objects.new("cam", bpy.data.cameras.new("cam")))
    apply_camera(obj, scene, cam)
    back = camera_from_blender(obj, scene)
    assert back.image_size == cam.image_size
    np.testing.assert_allclose(back.K, cam.K, atol=1e-4)
    np.testing.assert_allclose(back.R, cam.R, atol=1e-6)
    np.testing.assert_allclose(back.t, cam.t, atol=1e-5)


@pytest.mark.slow
@pytest.mark.parametrize("fx, fy, cx, cy", [(60, 75, 30.2, 26.7), (70, 56, 34.9, 20.1)])
def test_projected_points_land_on_rendered_pixels(fx, fy, cx, cy):
    """Small emissive spheres on black: each blob's centroid is calib's projection (< 0.15 px)."""
    import bpy
    from scipy import ndimage

    from studio.render import bpyutil, cycles
    from studio.render.blender_camera import apply_camera

    cam = _camera(fx, fy, cx, cy)
    scene = bpyutil.new_scene()
    obj = bpyutil.link(scene, bpy.data.objects.new("cam", bpy.data.cameras.new("cam")))
    apply_camera(obj, scene, cam)
    glow = bpyutil.emission_material("glow")
    for i, p in enumerate(POINTS):
        bpyutil.mesh_object(scene, f"dot{i}", *bpyutil.uv_sphere(p, 0.12, 32, 16), material=glow)
    cycles.configure_cycles(scene, samples=16, denoise=False)
    img = cycles.render_array(scene)[..., 0]
    assert img.shape == (48, 64)
    labels, n = ndimage.label(img > 0.01)
    assert n == len(POINTS)
    found = np.array(ndimage.center_of_mass(img, labels, range(1, n + 1)))[:, ::-1]  # (u, v)
    expected = cam.project(POINTS)
    d = np.linalg.norm(found[:, None] - expected[None], axis=2)
    assert np.all(d.min(axis=1) < 0.15), d.min(axis=1)
    assert sorted(d.argmin(axis=1)) == list(range(len(POINTS)))
