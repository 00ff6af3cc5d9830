"""Real data: the Middlebury dinoSparseRing (16 calibrated views); skipped without ../shared."""

import numpy as np

from recon.frame import HullOptions, carve_frame
from recon.mesh import hull_mesh
from recon.raster import rasterize_silhouette
from reports.metrics import iou


def dino_silhouette(path):
    """The README's recipe: threshold at 0.19, dilate by 10 px, erode by 7 px."""
    import cv2

    img = cv2.imread(str(path)).astype(float) / 255
    m = (img.max(axis=2) > 0.19).astype(np.uint8)
    m = cv2.dilate(m, np.ones((21, 21), np.uint8))
    return cv2.erode(m, np.ones((15, 15), np.uint8)) > 0


def test_dino_hull_reprojects_in_every_good_view(shared_assets):
    from calib.importers.middlebury import load_middlebury_par

    d = shared_assets / "multiview" / "dinoSparseRing"
    rig = load_middlebury_par(d / "dinoSR_par.txt")
    good = [s.strip().removesuffix(".png") for s in (d / "dinoSR_good_silhouette_images.txt").read_text().split()]
    cams = [rig[n] for n in good]
    masks = [dino_silhouette(d / f"{n}.png") for n in good]
    hull, _ = carve_frame(cams, masks, HullOptions(resolution=96))
    mesh = hull_mesh(hull.occupancy, hull.grid)
    for cam, m in zip(cams, masks):
        r = rasterize_silhouette(mesh.vertices, mesh.faces, cam)
        assert iou(r, m) >= 0.95, cam.name
