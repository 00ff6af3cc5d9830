import numpy as np

from calib.camera import Camera
from calib.virtual import CanonicalFrame
from recon.raster import rasterize_silhouette
from reports.metrics import iou
from studio.canonical.baseline_planar import billboard_plane, planar_shadow


def _cutout(g, h, width, normal):
    """A flat vertical rectangle (V, 3), (F, 3) standing at g with horizontal ``normal``."""
    n = np.asarray(normal, float)
    side = np.cross([0, 0, 1.0], n)
    side /= np.linalg.norm(side)
    c = [g - side * width / 2, g + side * width / 2, g + side * width / 2 + [0, 0, h], g - side * width / 2 + [0, 0, h]]
    return np.array(c), np.array([[0, 1, 2], [0, 2, 3]])


def test_flat_cutout_gets_its_exact_shadow():
    g = np.array([0.2, -0.1, 0.0])
    cam = Camera.look_at([3.0, 1.0, 2.0], g + [0, 0, 0.9], image_size=(320, 240), fov_deg=50)
    frame = CanonicalFrame(g, 1.7, n=96)
    plane = billboard_plane(cam, frame)
    v, f = _cutout(g, 1.7, 0.6, plane.normal)
    mask = rasterize_silhouette(v, f, cam)
    for light in ([1.0, 3.0, 3.0], [-2.0, 2.5, 2.0]):
        truth = rasterize_silhouette(v, f, frame.camera(np.array(light)))
        pred = planar_shadow(mask, cam, frame, np.array(light))
        assert iou(pred, truth) > 0.9


def test_light_in_the_billboard_plane_gives_a_sliver():
    g = np.zeros(3)
    cam = Camera.look_at([3.0, 0.0, 1.5], [0, 0, 0.9], image_size=(160, 120), fov_deg=50)
    frame = CanonicalFrame(g, 1.7, n=64)
    v, f = _cutout(g, 1.7, 0.6, [1.0, 0, 0])
    mask = rasterize_silhouette(v, f, cam)
    edge_on = planar_shadow(mask, cam, frame, np.array([0.0, 3.0, 1.7]))  # theta = 90 deg
    facing = planar_shadow(mask, cam, frame, np.array([3.0, 0.3, 1.7]))
    assert (edge_on >= 0.5).sum() < 0.1 * (facing >= 0.5).sum()
