"""Small analytic test subjects and camera rings, for tests and benchmarks (no assets needed).

All in the world frame of :mod:`calib.camera` (metres, Z up, floor z = 0).
"""

from __future__ import annotations

import numpy as np

from calib.camera import Camera


def sphere(radius: float = 0.5, center=(0.0, 0.0, 0.0), subdivisions: int = 4):
    """An icosphere: ((V, 3) float world vertices, (F, 3) int faces)."""
    import trimesh

    m = trimesh.creation.icosphere(subdivisions, radius=radius)
    return np.asarray(m.vertices) + np.asarray(center, float), np.asarray(m.faces)


def capsule_person(height: float = 1.75, g=(0.0, 0.0), stride: float = 0.25, arm_raise: float = 0.3):
    """A person of capsules standing on z = 0 at ``g`` (x, y): ((V, 3) vertices, (F, 3) faces).

    ``stride`` spreads the feet along x (metres), ``arm_raise`` lifts the arms (radians).
    The top of the head is at ``height``.
    """
    import trimesh

    s = height / 1.75
    gx, gy = g
    parts = []

    def limb(a, b, r):
        a, b = np.asarray(a, float) * s, np.asarray(b, float) * s
        seg = b - a
        c = trimesh.creation.capsule(height=np.linalg.norm(seg), radius=r * s, count=[12, 12])
        z = np.array([0.0, 0.0, 1.0])
        d = seg / np.linalg.norm(seg)
        T = trimesh.geometry.align_vectors(z, d)
        T[:3, 3] = 0.5 * (a + b)
        c.apply_transform(T)
        parts.append(c)

    hw = 0.5 * stride / s
    limb((-hw, -0.1, 0.06), (-0.02, -0.1, 0.9), 0.06)  # legs: feet touch z = 0 (radius 0.06)
    limb((hw, 0.1, 0.06), (0.02, 0.1, 0.9), 0.06)
    limb((0, 0, 0.95), (0, 0, 1.42), 0.15)  # torso
    ca, sa = np.cos(arm_raise), np.sin(arm_raise)
    for side in (-1, 1):
        limb((0, side * 0.2, 1.4), (0, side * (0.2 + 0.55 * sa), 1.4 - 0.55 * ca), 0.045)
    head = trimesh.creation.icosphere(3, radius=0.11 * s)
    head.apply_translation([0, 0, 1.64 * s])
    parts.append(head)
    m = trimesh.util.concatenate(parts)
    v = np.asarray(m.vertices)
    v[:, 2] += height - v[:, 2].max()
    v[:, 2] -= min(0.0, v[:, 2].min())
    return v + [gx, gy, 0.0], np.asarray(m.faces)


def ring_cameras(n: int, radius: float = 3.0, height: float = 1.6, target=(0.0, 0.0, 0.9),
                 image_size=(640, 480), fov_deg: float = 50.0, jitter: float = 0.0, seed: int = 0) -> list[Camera]:
    """``n`` cameras on a horizontal ring around ``target``, named cam00, cam01, ...

    ``jitter`` (metres) moves each camera's height randomly, so views are not coplanar.
    """
    rng = np.random.default_rng(seed)
    cams = []
    for i in range(n):
        a = 2 * np.pi * i / n
        z = height + jitter * rng.uniform(-1, 1)
        c = [radius * np.cos(a), radius * np.sin(a), z]
        cams.append(Camera.look_at(c, target, image_size=image_size, fov_deg=fov_deg, name=f"cam{i:02d}"))
    return cams


def sphere_cameras(n: int, radius: float = 3.0, target=(0.0, 0.0, 0.0), image_size=(320, 240),
                   fov_deg: float = 40.0) -> list[Camera]:
    """``n`` cameras spread evenly over a sphere (Fibonacci) around ``target``, looking at it."""
    i = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * i / n)
    th = np.pi * (1 + 5 ** 0.5) * i
    dirs = np.c_[np.cos(th) * np.sin(phi), np.sin(th) * np.sin(phi), np.cos(phi)]
    cams = []
    for k, d in enumerate(dirs):
        up = (0.0, 0.0, 1.0) if abs(d[2]) < 0.95 else (1.0, 0.0, 0.0)
        cams.append(Camera.look_at(np.asarray(target) + radius * d, target, up=up, image_size=image_size,
                                   fov_deg=fov_deg, name=f"cam{k:02d}"))
    return cams
