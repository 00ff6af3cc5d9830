"""The Cycles scene, built once and updated per frame.

:class:`ShadowScene` holds the receivers (floor, walls, bunny), the render camera,
one light and one gobo per light, and the hull caster. Per frame only the gobos'
textures and transforms, the hull mesh and the lights change (:meth:`set_frame`);
:meth:`render` draws one variant:

- ``none``: no subject shadow;
- ``hull``: the hull mesh as a shadow-only caster;
- ``canonical`` / ``temporal``: the gobos (``temporal`` is the same with smoothed
  textures; which textures is the caller's choice, so both are "canonical" here).

Several lights either render one light at a time and add the images (``superpose``,
paper Sec. 3.2: light is linear) or render once with Cycles shadow linking, each
light's blockers excluding the other lights' gobos (``link``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from calib.camera import Camera
from calib.errors import InputError
from calib.virtual import CanonicalFrame
from studio.interrupts import import_quietly
from studio.render import bpyutil, cycles
from studio.render.blender_camera import apply_camera
from studio.render.bpyutil import set_mesh_data
from studio.render.cycles import render_array
from studio.render.gobo import new_gobo, shadow_only, update_gobo
from studio.render.layout import Layout, receivers
from studio.render.lights import LightSpec, new_light_object, update_light_object

VARIANTS = ("none", "hull", "canonical", "temporal")
MULTI_LIGHT = ("superpose", "link")


@dataclass
class FrameState:
    """One frame's inputs: the canonical frame, per-light textures (N, N) and the hull."""

    frame: CanonicalFrame | None = None
    textures: dict[str, np.ndarray] = field(default_factory=dict)
    hull: tuple[np.ndarray, np.ndarray] | None = None  # (V, 3) world, (F, 3) int
    lights: list[LightSpec] | None = None


class ShadowScene:
    """A bpy scene for one camera, layout and set of lights (see module doc).

    Building one resets Blender to factory settings, so only one ShadowScene is alive
    at a time; build it once and update it per frame.
    """

    def __init__(self, camera: Camera, layout: Layout, lights: list[LightSpec], *,
                 samples: int = 16, denoise: bool = True, seed: int = 0, texture_size: int = 128,
                 multi_light: str = "superpose", threads: int = 0):
        bpy = import_quietly("bpy")  # an interrupt inside bpy's start-up breaks Blender (studio.interrupts)
        if not lights:
            raise InputError("render: at least one light is needed")
        if multi_light not in MULTI_LIGHT:
            raise InputError(f"render: multi_light must be one of {MULTI_LIGHT}, got {multi_light!r}")
        self.multi_light = multi_light
        self.lights = list(lights)
        self.layout = layout
        self.camera = camera
        self.scene = scene = bpyutil.new_scene()
        cycles.configure_cycles(scene, samples, denoise, seed, threads)
        self.receivers = {}
        for r in receivers(layout):
            mat = bpyutil.diffuse_material(f"{r.name}_material", r.color)
            self.receivers[r.name] = bpyutil.mesh_object(scene, r.name, r.vertices, r.faces, mat)
        self.camera_obj = bpyutil.link(scene, bpy.data.objects.new("camera", bpy.data.cameras.new("camera")))
        apply_camera(self.camera_obj, scene, camera)
        self.light_objs = [new_light_object(scene, s) for s in self.lights]
        self.gobos = [new_gobo(scene, f"gobo_{s.name}", texture_size) for s in self.lights]
        self.hull_obj = bpyutil.mesh_object(scene, "hull", np.zeros((3, 3)), [[0, 1, 2]],
                                            bpyutil.diffuse_material("hull_material"))
        shadow_only(self.hull_obj)
        self._setup_linking()
        self.state = FrameState(lights=self.lights)
        target = np.array([*layout.floor_center, 0.0])
        for obj, spec in zip(self.light_objs, self.lights):
            self._place_light(obj, spec, target)
        self.variant = None
        self.set_variant("none")

    # ----- per-frame updates ------------------------------------------------
    def _place_light(self, obj, spec: LightSpec, target) -> None:
        update_light_object(obj, spec, target)

    def _setup_linking(self) -> None:
        """``link`` mode: light i's blockers are everything but the other lights' gobos."""
        import bpy

        if self.multi_light != "link" or len(self.lights) < 2:
            return
        for i, light in enumerate(self.light_objs):
            coll = bpy.data.collections.new(f"blockers_{light.name}")
            for j, gobo in enumerate(self.gobos):
                if j != i:
                    coll.objects.link(gobo)
            light.light_linking.blocker_collection = coll
            for item in coll.collection_objects:  # only excluded objects: everything else blocks
                item.light_linking.link_state = "EXCLUDE"

    def set_lights(self, lights: list[LightSpec]) -> None:
        """Move the lights (same number, names and kinds as at build time)."""
        if [l.name for l in lights] != [l.name for l in self.lights]:
            raise InputError("render: the lights changed names or number between frames")
        self.lights = list(lights)
        self.state.lights = self.lights
        target = self.state.frame.center if self.state.frame is not None else np.zeros(3)
        for obj, spec in zip(self.light_objs, self.lights):
            self._place_light(obj, spec, target)

    def set_frame(self, frame: CanonicalFrame | None, textures: dict | None = None, hull=None,
                  lights: list[LightSpec] | None = None, gobo_distance: float | None = None) -> None:
        """Update what changes per frame: lights, gobo textures + transforms, hull mesh.

        ``textures`` maps light names to (N, N) canonical shadows on ``frame``'s plane for
        that light; ``hull`` is ((V, 3) float world, (F, 3) int) or None.
        """
        if lights is not None:
            self.set_lights(lights)
        self.state.frame = frame
        if frame is not None:
            for obj, spec in zip(self.light_objs, self.lights):
                self._place_light(obj, spec, frame.center)
        for gobo, spec in zip(self.gobos, self.lights):
            tex = (textures or {}).get(spec.name)
            if tex is not None:
                if frame is None:
                    raise InputError("render: a canonical shadow texture needs its canonical frame (g, h)")
                update_gobo(gobo, frame, spec.L, tex, gobo_distance)
        self.state.textures = dict(textures or {})
        if hull is not None:
            set_mesh_data(self.hull_obj.data, *hull)
        self.state.hull = hull

    # ----- variants and rendering -------------------------------------------
    def set_variant(self, variant: str, only_light: int | None = None) -> None:
        """Show the casters of ``variant``; ``only_light`` = i renders light i alone (and its gobo)."""
        if variant not in VARIANTS:
            raise InputError(f"render: variant must be one of {', '.join(VARIANTS)}, got {variant!r}")
        gobo_on = variant in ("canonical", "temporal")
        missing = [s.name for s in self.lights if gobo_on and s.name not in self.state.textures]
        if missing:
            raise InputError(f"render: variant {variant!r} has no canonical shadow for light(s) {missing}")
        if variant == "hull" and self.state.hull is None:
            raise InputError("render: variant 'hull' needs a hull mesh for this frame")
        for i, (light, gobo) in enumerate(zip(self.light_objs, self.gobos)):
            on = only_light is None or only_light == i
            light.hide_render = not on
            gobo.hide_render = not (gobo_on and on)
        self.hull_obj.hide_render = variant != "hull"
        self.variant = variant

    def render(self, variant: str) -> tuple[np.ndarray, float]:
        """(H, W, 4) float32 linear RGBA of ``variant`` and the wall time in seconds.

        With several lights in ``superpose`` mode, one render per light, added.
        """
        t0 = time.perf_counter()
        n = len(self.lights)
        if n == 1 or self.multi_light == "link" or variant in ("none", "hull"):
            self.set_variant(variant)
            img = render_array(self.scene)
        else:
            img = None
            for i in range(n):
                self.set_variant(variant, only_light=i)
                layer = render_array(self.scene)
                img = layer if img is None else img + layer
            img[..., 3] = np.minimum(img[..., 3], 1.0)
        return img, time.perf_counter() - t0

    def render_layers(self, variant: str) -> list[np.ndarray]:
        """One (H, W, 4) float32 linear render per light, each light (and its gobo) alone."""
        out = []
        for i in range(len(self.lights)):
            self.set_variant(variant, only_light=i)
            out.append(render_array(self.scene))
        self.set_variant(variant)
        return out

    def render_direct(self) -> list[np.ndarray]:
        """One (H, W, 4) float32 linear render per light of its *direct* light alone, variant ``none``.

        Cycles with no bounces (``max_bounces`` 0) keeps only the light that reaches a surface
        the camera sees straight from the light: Diffuse Direct x Diffuse Color (the
        receivers are plain diffuse, so there is no glossy part). The bounce settings are
        restored afterwards.
        """
        c = self.scene.cycles
        saved = (c.max_bounces, c.diffuse_bounces)
        c.max_bounces, c.diffuse_bounces = 0, 0
        try:
            return self.render_layers("none")
        finally:
            c.max_bounces, c.diffuse_bounces = saved

    def set_quality(self, samples: int | None = None, denoise: bool | None = None) -> None:
        """Change samples or denoising without rebuilding."""
        c = self.scene.cycles
        if samples is not None:
            c.samples = int(samples)
        if denoise is not None:
            c.use_denoising = bool(denoise)
