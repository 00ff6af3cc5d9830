"""Which camera disagrees most, and how well the cameras pin the subject down.

- :func:`mask_coverage` / :func:`worst_camera`: for an empty or suspicious hull, carve a coarse
  hull from all the *other* cameras and measure how much of each camera's mask it covers when
  projected into it. A camera whose calibration or masks are wrong is the one whose mask the
  others' hull covers least.
- :func:`hull_coverage`: per camera, the fraction of its mask that the hull (from all cameras)
  covers: cheap, once per frame, from the hull's mesh.
- :func:`sees_whole` and :func:`silhouette_directions`: whether a camera sees the whole subject
  (a non-empty mask that does not touch the image border), and how many distinct silhouette
  directions a set of cameras gives (two cameras facing each other carve almost the same volume).
"""

from __future__ import annotations

import numpy as np

from calib.camera import Camera
from calib.errors import InputError
from recon.bounds import frustum_bounds
from recon.carve import carve
from recon.grid import Grid

COARSE = 40


def projected_cover(points, voxel_size: float, camera: Camera) -> np.ndarray:
    """(N, 3) world voxel centres -> (H, W) bool: the pixels they cover in ``camera`` (discs of a voxel)."""
    import cv2

    w, h = camera.image_size
    out = np.zeros((h, w), np.uint8)
    if len(points) == 0:
        return out.astype(bool)
    uv, z = camera.project_with_depth(points)
    ok = camera.in_image(uv) & (z > 1e-6)
    if not ok.any():
        return out.astype(bool)
    ij = np.floor(uv[ok] + 0.5).astype(int)
    out[ij[:, 1], ij[:, 0]] = 1
    r = int(np.ceil(np.median(voxel_size * camera.K[0, 0] / z[ok])))
    if r > 0:
        out = cv2.dilate(out, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1)))
    return out.astype(bool)


def mask_coverage(cameras: list[Camera], masks, outside: str = "keep", resolution: int = COARSE) -> dict[str, float]:
    """Camera name -> fraction of its mask covered by the hull carved from the other cameras."""
    cover = {}
    for k, (cam, m) in enumerate(zip(cameras, masks)):
        others = [c for i, c in enumerate(cameras) if i != k]
        other_masks = [x for i, x in enumerate(masks) if i != k]
        m = np.asarray(m, bool)
        if not others or not m.any():
            cover[cam.name] = 0.0
            continue
        try:
            grid = Grid.from_box(*frustum_bounds(others, other_masks), resolution)
        except InputError:
            cover[cam.name] = float("nan")  # the others disagree among themselves
            continue
        hull = carve(others, other_masks, grid, outside)
        proj = projected_cover(hull.points(), grid.voxel_size, cam)
        cover[cam.name] = float((proj & m).sum() / m.sum())
    return cover


def worst_camera(cameras: list[Camera], masks, outside: str = "keep") -> str:
    """One line naming the camera that disagrees most with the others, with every camera's coverage."""
    cover = mask_coverage(cameras, masks, outside)
    finite = {n: c for n, c in cover.items() if np.isfinite(c)}
    if not finite:
        return "no camera could be singled out (every subset of cameras disagrees)"
    worst = min(finite, key=finite.get)
    listing = ", ".join(f"{n} {100 * c:.0f}%" for n, c in sorted(cover.items(), key=lambda kv: kv[1]))
    return (f"camera {worst!r} disagrees most: the hull carved from the other cameras covers only "
            f"{100 * finite[worst]:.0f}% of its mask (coverage per camera: {listing})")


def hull_coverage(vertices, faces, cameras: list[Camera], masks) -> dict[str, float]:
    """Camera name -> the fraction of its mask ((H, W) bool) covered by the hull mesh's silhouette
    ((V, 3) float world, (F, 3) int) in it (NaN for an empty mask)."""
    from recon.raster import rasterize_silhouette

    out = {}
    for cam, m in zip(cameras, masks):
        m = np.asarray(m, bool)
        n = int(m.sum())
        out[cam.name] = float((rasterize_silhouette(vertices, faces, cam) & m).sum() / n) if n else float("nan")
    return out


def touches_border(mask) -> bool:
    """Whether ``mask`` ((H, W), nonzero = subject) has a pixel on the image border (the subject is cut)."""
    m = np.asarray(mask, bool)
    return bool(m[0].any() or m[-1].any() or m[:, 0].any() or m[:, -1].any())


def sees_whole(mask) -> bool:
    """Whether ``mask`` ((H, W) bool) holds the subject whole: non-empty, and not touching the image border."""
    return bool(np.asarray(mask, bool).any()) and not touches_border(mask)


def silhouette_directions(cameras: list[Camera], target, up=(0.0, 0.0, 1.0), tol_deg: float = 15.0) -> int:
    """How many distinct silhouette directions ``cameras`` give on ``target`` (3,) world: their
    azimuths about ``up`` modulo 180 degrees, counted at ``tol_deg`` resolution (a direction less than
    ``tol_deg`` from the last one counted adds nothing), so a ring of 16 counts 8 at 15 degrees."""
    up = np.asarray(up, float) / np.linalg.norm(up)
    angles = []
    for cam in cameras:
        d = np.asarray(target, float) - cam.center
        d -= (d @ up) * up
        if np.linalg.norm(d) < 1e-9:  # straight above: no horizontal direction
            continue
        e1 = np.cross(up, [1.0, 0.0, 0.0] if abs(up[0]) < 0.9 else [0.0, 1.0, 0.0])
        e1 /= np.linalg.norm(e1)
        angles.append(np.degrees(np.arctan2(d @ np.cross(up, e1), d @ e1)) % 180.0)
    if not angles:
        return 0
    a = np.sort(angles)
    count, last = 1, a[0]
    for x in a[1:]:  # greedy: a new direction at least tol_deg from the last one counted
        if x - last >= tol_deg:
            count, last = count + 1, x
    if count > 1 and a[0] + 180.0 - last < tol_deg:  # the last one wraps round onto the first
        count -= 1
    return count
