"""Cycles RGB frames of a character in a plain lit studio, for a few chosen cameras.

The scene is built once: a large light-grey floor on the calibration's floor plane, a
sun and a soft grey world, one Blender camera per chosen calibrated camera (through
:func:`studio.render.blender_camera.apply_camera`, the project's one conversion). Only
the character's pose changes per frame:

- a character that owns a Blender scene (``GltfCharacter``: ``scene`` and
  ``pose_blender``) is rendered in it, with its own materials and textures;
- any other :class:`~studio.synth.character.Character` becomes one mesh object with a
  plain diffuse material, whose vertices are replaced per frame.

Either way the pose rendered is exactly the ``vertices`` that the masks come from.
Cycles runs on the CPU at low samples with OpenImageDenoise. Blender has no OpenCV
distortion: a camera with distortion is rendered ideal on a canvas grown to cover its
whole distorted view (:func:`ideal_cover`) and warped into it.
"""

from __future__ import annotations

import math

import numpy as np

from calib.camera import Camera
from calib.plane import Plane
from studio.interrupts import import_quietly
from studio.render.blender_camera import apply_camera
from studio.render.bpyutil import diffuse_material, mesh_object, quiet_stdout
from studio.render.cycles import configure_cycles, render_array, to_srgb8

FLOOR_SIZE = 30.0  # metres, side of the floor quad
FLOOR_COLOR = (0.55, 0.55, 0.55)
SUBJECT_COLOR = (0.45, 0.32, 0.25)
WORLD_COLOR = (0.55, 0.6, 0.7)


class RgbRenderer:
    """Renders a character's frames for ``cameras`` (list of :class:`calib.camera.Camera`).

    Args:
        character: a Character; one with ``scene`` and ``pose_blender`` is rendered in place.
        cameras: the cameras to render (their names name the outputs).
        samples: Cycles samples per pixel (denoised, 4-16 look clean).
        floor: the floor plane (default z = 0).
        seed: Cycles' sampling seed.
        threads: render threads (0: all cores).
    """

    def __init__(self, character, cameras: list[Camera], samples: int = 8, floor: Plane | None = None,
                 seed: int = 0, threads: int = 0):
        self.character = character
        self.cameras = list(cameras)
        self._owns_scene = hasattr(character, "pose_blender") and hasattr(character, "scene")
        self.scene = character.scene if self._owns_scene else self._proxy_scene()
        with quiet_stdout():  # Cycles logs its (absent) GPU back-ends on first use
            configure_cycles(self.scene, samples=samples, denoise=True, seed=seed, threads=threads)
        _fast_settings(self.scene)
        _add_studio(self.scene, floor or Plane.floor())
        self._cam_objs = {c.name: _camera_object(self.scene, c.name) for c in self.cameras}

    def _proxy_scene(self):
        bpy = import_quietly("bpy")  # the first bpy import of a MakeHuman run (studio.interrupts)

        scene = bpy.data.scenes.new(f"studio:rgb:{self.character.name}")
        verts = self.character.vertices(0)
        self._proxy = mesh_object(scene, f"subject:{self.character.name}", verts, self.character.faces,
                                  material=diffuse_material("subject", SUBJECT_COLOR))
        self._proxy.data.shade_smooth()
        return scene

    def pose(self, frame: int) -> np.ndarray:
        """Pose the scene at character ``frame``; (V, 3) float, world: the vertices rendered."""
        if self._owns_scene:
            return self.character.pose_blender(frame)
        verts = self.character.vertices(frame)
        mesh = self._proxy.data
        mesh.vertices.foreach_set("co", np.asarray(verts, np.float32).ravel())
        mesh.update()
        return verts

    def render(self) -> dict[str, np.ndarray]:
        """Render the current pose: camera name -> (H, W, 3) uint8 sRGB image."""
        out = {}
        for cam in self.cameras:
            ideal, offset = ideal_cover(cam)
            apply_camera(self._cam_objs[cam.name], self.scene, ideal)
            with quiet_stdout():
                linear = render_array(self.scene)
            rgb = to_srgb8(linear[..., :3])
            out[cam.name] = _distort(rgb, cam, offset) if cam.has_distortion else rgb
        return out


def ideal_cover(camera: Camera) -> tuple[Camera, np.ndarray]:
    """The distortion-free camera to render for ``camera``, and its (2,) pixel offset.

    Without distortion, ``camera`` itself. With it, the same rotation and focal length on a
    canvas grown so that every pixel of the distorted image has its ideal position inside
    (so barrel corners are not black); ideal pixel p of ``camera`` is p + offset there.
    """
    if not camera.has_distortion:
        return camera, np.zeros(2)
    w, h = camera.image_size
    u, v = np.arange(w, dtype=float), np.arange(h, dtype=float)
    border = np.concatenate([np.c_[u, np.zeros(w)], np.c_[u, np.full(w, h - 1.0)],
                             np.c_[np.zeros(h), v], np.c_[np.full(h, w - 1.0), v]])
    ideal = camera.undistort_pixels(border)
    lo = np.maximum(0, np.ceil(-ideal.min(axis=0) + 1)).astype(int)
    hi = np.maximum(0, np.ceil(ideal.max(axis=0) - [w - 1, h - 1] + 1)).astype(int)
    K = camera.K.copy()
    K[:2, 2] += lo
    size = (w + lo[0] + hi[0], h + lo[1] + hi[1])
    return camera.replace(K=K, dist=np.zeros(5), image_size=size), lo.astype(float)


def _distort(image, camera: Camera, offset) -> np.ndarray:
    """(H', W', 3) render of :func:`ideal_cover`'s camera -> (H, W, 3) image of ``camera``."""
    import cv2

    w, h = camera.image_size
    u, v = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))
    ideal = camera.undistort_pixels(np.stack([u.ravel(), v.ravel()], axis=1)) + offset
    mx = ideal[:, 0].reshape(h, w).astype(np.float32)
    my = ideal[:, 1].reshape(h, w).astype(np.float32)
    return cv2.remap(np.ascontiguousarray(image), mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def _fast_settings(scene) -> None:
    """Cheaper Cycles settings for a plain lit studio: measured at 640x480, 8 samples, CPU,
    about 4.5 CPU-seconds per frame against 10 with the ACCURATE denoising prefilter."""
    c = scene.cycles
    c.denoising_prefilter = "FAST"
    c.use_adaptive_sampling = False  # no faster at under 16 samples
    c.use_light_tree = False  # one sun and the world
    c.max_bounces, c.diffuse_bounces = 2, 1


def _camera_object(scene, name: str):
    import bpy

    obj = bpy.data.objects.new(f"rgb:{name}", bpy.data.cameras.new(f"rgb:{name}"))
    scene.collection.objects.link(obj)
    return obj


def _add_studio(scene, floor: Plane) -> None:
    """A light-grey floor quad on ``floor``, a soft sun and a grey-blue world, added to ``scene``."""
    import bpy
    from mathutils import Euler, Matrix, Vector

    half = FLOOR_SIZE / 2
    quad = np.array([[-half, -half, 0], [half, -half, 0], [half, half, 0], [-half, half, 0]], float)
    floor_obj = mesh_object(scene, "studio_floor", quad, [[0, 1, 2], [0, 2, 3]],
                            material=diffuse_material("studio_floor", FLOOR_COLOR))
    n = Vector(floor.normal.tolist())
    floor_obj.matrix_world = Matrix.Translation(n * floor.offset) @ n.to_track_quat("Z", "Y").to_matrix().to_4x4()
    sun = bpy.data.objects.new("studio_sun", bpy.data.lights.new("studio_sun", "SUN"))
    sun.data.energy = 3.0
    sun.data.angle = math.radians(8.0)
    sun.rotation_euler = Euler((math.radians(40.0), 0.0, math.radians(30.0)))
    scene.collection.objects.link(sun)
    world = bpy.data.worlds.new("studio_world")  # Blender 5 gives it a Background node
    bg = world.node_tree.nodes.get("Background")
    bg.inputs["Color"].default_value = (*WORLD_COLOR, 1.0)
    bg.inputs["Strength"].default_value = 0.6
    scene.world = world
