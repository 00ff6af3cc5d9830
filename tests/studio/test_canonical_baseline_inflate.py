import numpy as np
import trimesh

from calib.camera import Camera
from calib.virtual import CanonicalFrame
from recon.raster import rasterize_silhouette
from reports.metrics import iou
from studio.canonical.baseline_inflate import inflated_points, inflated_shadow, outline_distance
from studio.canonical.baseline_planar import planar_shadow
from studio.canonical.canonicalize import canonical_mask

R = 0.5  # sphere radius (m), resting on the floor at g = 0


def _scene(n=96):
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=R)
    verts = np.asarray(sphere.vertices) + [0.0, 0.0, R]
    cam = Camera.look_at([4.0, 0.0, R], [0.0, 0.0, R], image_size=(320, 240), fov_deg=40)
    frame = CanonicalFrame(np.zeros(3), 2 * R, n=n)
    mask = rasterize_silhouette(verts, np.asarray(sphere.faces), cam)
    return verts, np.asarray(sphere.faces), cam, frame, canonical_mask(mask, cam, frame), mask


def test_outline_distance_of_a_disc_peaks_at_its_radius():
    n = 65
    yy, xx = np.mgrid[:n, :n]
    disc = ((xx - 32) ** 2 + (yy - 32) ** 2 <= 20 ** 2).astype(np.float32)
    d = outline_distance(disc)
    assert d[32, 32] == np.max(d) and abs(d[32, 32] - 21) < 1.0
    assert np.all(d[disc == 0] == 0)


def test_unit_thickness_inflates_a_disc_inside_its_sphere():
    _, _, cam, frame, canon, _ = _scene()
    pts = inflated_points(canon, cam.center, frame, thickness=1.0)
    r = np.linalg.norm(pts - [0.0, 0.0, R], axis=1)
    texel = frame.side / frame.n
    assert r.max() < R + 2 * texel  # a double cone inscribed in the sphere
    depth = np.abs(pts[:, 0])  # the camera looks along -x, so depth about the billboard is |x|
    assert abs(depth.max() - R) < 2 * texel


def test_side_light_gets_a_full_shadow_where_the_flat_cutout_gets_a_sliver():
    verts, faces, cam, frame, canon, mask = _scene()
    light = np.array([0.0, 3.0, R])  # 90 degrees from the camera
    truth = rasterize_silhouette(verts, faces, frame.camera(light))
    ours = inflated_shadow(canon, cam.center, frame, light, thickness=1.0)
    flat = planar_shadow(mask, cam, frame, light)
    assert iou(flat, truth) < 0.2
    assert iou(ours, truth) > 0.55  # the double cone's side view is a rhombus in the disc
    assert (ours * truth).sum() / ours.sum() > 0.95


def test_zero_thickness_is_the_flat_cutout():
    _, _, cam, frame, canon, mask = _scene()
    light = np.array([3.0, 1.5, 2.5])
    ours = inflated_shadow(canon, cam.center, frame, light, thickness=0.0)
    assert iou(ours, planar_shadow(mask, cam, frame, light)) > 0.9


def test_empty_mask_casts_no_shadow():
    _, _, cam, frame, canon, _ = _scene(n=32)
    out = inflated_shadow(np.zeros_like(canon), cam.center, frame, np.array([3.0, 1.0, 2.0]))
    assert out.shape == (32, 32) and not out.any()
