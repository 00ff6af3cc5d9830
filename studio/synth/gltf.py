"""Animated glTF 2.0 characters through bpy's importer (the :class:`~studio.synth.character.Character` protocol).

Each character is imported into its own Blender scene (bpy's importer turns glTF's
Y-up into Blender's Z-up world; units as authored). One action is chosen by name and
evaluated per frame with ``scene.frame_set`` and the evaluated meshes (depsgraph);
the drawn meshes are triangulated and concatenated in a fixed order, so ``faces``
never changes.

Placement, done by one root empty above the imported objects (so a render of the
Blender scene matches :meth:`GltfCharacter.vertices` exactly):

- scale: a character with a ``height`` is scaled uniformly so that its reference pose
  (frame 0 of its ``reference_motion``) is that tall; otherwise units are kept;
- horizontal: the clip's mean vertex centroid is moved to the origin. The shipped clips
  are in-place loops with no root motion; whatever in-place sway a clip has is kept;
- vertical (``grounding``): ``"frame"`` (default) puts each frame's lowest point on
  z = 0, since these clips bob their roots through the floor; ``"clip"`` applies one
  offset for the whole clip (its lowest point over all frames on z = 0), which keeps
  jumps and the flight phase of a run.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from calib.errors import InputError
from calib.similarity import height_hint
from studio.console import warn
from studio.interrupts import import_quietly, native_call
from studio.render.bpyutil import quiet_stdout

GLTF_DIR = Path(__file__).resolve().parents[1] / "assets" / "gltf"
NOT_DRAWN_COLLECTION = "glTF_not_exported"
PLACEMENT_SAMPLES = 120  # frames evaluated (a few ms each) to centre and ground the clip


@dataclass(frozen=True)
class GltfAsset:
    """A shipped glTF character: its file, default motion and placement.

    Attributes:
        file: file name under studio/assets/gltf.
        default_motion: the motion used when none is asked for.
        aliases: friendly motion names -> action names.
        height: standing height in metres to scale to, or None to keep the file's units.
        reference_motion: the action whose frame 0 defines the standing height.
    """

    file: str
    default_motion: str
    aliases: dict[str, str] = field(default_factory=dict)
    height: float | None = None
    reference_motion: str | None = None


GLTF_ASSETS: dict[str, GltfAsset] = {
    "CesiumMan": GltfAsset("CesiumMan.glb", "walk", {"walk": "Anim_0"}),
    # authored about 3.9 units tall: scaled to a person's height
    "RobotExpressive": GltfAsset("RobotExpressive.glb", "Walking", height=1.7, reference_motion="Idle"),
}


def resolve_gltf(name_or_path) -> tuple[str, Path, GltfAsset]:
    """A shipped character's name (case-insensitive) or a .glb/.gltf path -> (name, path, asset)."""
    by_lower = {k.lower(): k for k in GLTF_ASSETS}
    key = by_lower.get(str(name_or_path).lower())
    if key is not None:
        asset = GLTF_ASSETS[key]
        return key, GLTF_DIR / asset.file, asset
    path = Path(name_or_path)
    if path.suffix.lower() not in (".glb", ".gltf"):
        raise InputError(f"character {name_or_path!r}: not a shipped glTF character "
                         f"({', '.join(GLTF_ASSETS)}) nor a .glb/.gltf file")
    if not path.is_file():
        raise InputError(f"{path}: no such glTF file")
    return path.stem, path, GltfAsset(path.name, "")


def _import_into_new_scene(path: Path, scene_name: str):
    """Import ``path`` into a new bpy scene; returns (scene, new objects, new actions)."""
    import bpy

    scene = bpy.data.scenes.new(scene_name)
    objs_before, acts_before = set(bpy.data.objects), set(bpy.data.actions)
    view_layer = scene.view_layers[0]
    with bpy.context.temp_override(scene=scene, view_layer=view_layer, collection=scene.collection), \
            quiet_stdout():
        try:
            with native_call():  # the importer is Python run by Blender, which swallows an interrupt
                result = bpy.ops.import_scene.gltf(filepath=str(path), disable_bone_shape=True,
                                                   import_select_created_objects=False)
        except RuntimeError as e:
            raise InputError(f"{path}: bpy's glTF importer failed ({str(e).splitlines()[0]})") from None
    if "FINISHED" not in result:
        raise InputError(f"{path}: bpy's glTF importer did not finish")
    objs = [o for o in bpy.data.objects if o not in objs_before]
    acts = [a for a in bpy.data.actions if a not in acts_before]
    return scene, objs, acts


def _animated_ids(objects) -> list:
    """The IDs among ``objects`` and their shape keys that the importer gave an action slot."""
    ids = list(objects) + [o.data.shape_keys for o in objects if o.type == "MESH" and o.data.shape_keys]
    return [i for i in ids if i.animation_data and i.animation_data.action_slot]


def _assign_action(action, animated_ids) -> None:
    """Switch each of ``animated_ids`` to ``action``, on the slot with the same identifier."""
    slots = {s.identifier: s for s in action.slots}
    for id_ in animated_ids:
        ad = id_.animation_data
        slot = slots.get(ad.action_slot.identifier) if ad.action_slot else None
        if slot is None:
            continue
        ad.action = action
        ad.action_slot = slot
        for track in ad.nla_tracks:
            track.mute = True


def _read_meshes(meshes, depsgraph):
    """World vertices (V, 3) and triangles (F, 3) of the evaluated ``meshes``, concatenated."""
    verts, faces, n = [], [], 0
    for obj in meshes:
        ev = obj.evaluated_get(depsgraph)
        mesh = ev.to_mesh()
        try:
            mesh.calc_loop_triangles()
            co = np.empty(len(mesh.vertices) * 3)
            mesh.vertices.foreach_get("co", co)
            tri = np.empty(len(mesh.loop_triangles) * 3, np.int64)
            mesh.loop_triangles.foreach_get("vertices", tri)
            M = np.array(ev.matrix_world)
        finally:
            ev.to_mesh_clear()
        verts.append(co.reshape(-1, 3) @ M[:3, :3].T + M[:3, 3])
        faces.append(tri.reshape(-1, 3) + n)
        n += len(co) // 3
    return np.concatenate(verts), np.concatenate(faces)


class GltfCharacter:
    """A glTF character playing one action, sampled at ``fps``; implements ``Character``.

    Args:
        character: a shipped name (``CesiumMan``, ``RobotExpressive``) or a .glb/.gltf path.
        motion: the action's name (case-insensitive; CesiumMan's only clip is ``walk``);
            None for the character's default.
        height: standing height in metres (None: the shipped default, or the file's units).
        grounding: ``"frame"`` or ``"clip"`` (see the module docstring).
        fps: sampling rate; None for the scene's frame rate from the importer (24).
    """

    def __init__(self, character="CesiumMan", motion: str | None = None, height: float | None = None,
                 grounding: Literal["frame", "clip"] = "frame", fps: float | None = None):
        bpy = import_quietly("bpy")  # not broken by a Ctrl-C (studio.interrupts)

        if grounding not in ("frame", "clip"):
            raise InputError(f"grounding must be 'frame' or 'clip', got {grounding!r}")
        self.name, path, asset = resolve_gltf(character)
        self.scene, objs, actions = _import_into_new_scene(path, f"studio:{self.name}")
        # a second import of the same file names its actions "Walking.001": key by the base name
        self._motion_names = sorted(re.sub(r"\.\d{3}$", "", a.name) for a in actions)
        self._actions = {re.sub(r"\.\d{3}$", "", a.name).lower(): a for a in actions}
        self._animated = _animated_ids(objs)
        self._meshes = sorted((o for o in objs if o.type == "MESH" and not o.hide_render
                               and NOT_DRAWN_COLLECTION not in {c.name for c in o.users_collection}),
                              key=lambda o: o.name)
        if not self._meshes:
            raise InputError(f"{path}: no drawable mesh in the glTF file")
        self.root = bpy.data.objects.new(f"studio_root:{self.name}", None)
        self.scene.collection.objects.link(self.root)
        for o in objs:
            if o.parent is None:
                o.parent = self.root
        self.grounding = grounding
        self._scene_fps = self.scene.render.fps / self.scene.render.fps_base
        self.fps = float(fps or self._scene_fps)
        self.faces = None
        self._scale_to(height if height is not None else asset.height, asset.reference_motion)
        self.motion = self._choose(motion or asset.default_motion, asset)
        self._place()

    # ----- set-up ----------------------------------------------------------
    def _action(self, name: str, asset: GltfAsset | None = None):
        aliases = {k.lower(): v for k, v in (asset.aliases if asset else {}).items()}
        key = aliases.get(name.lower(), name).lower()
        if key not in self._actions:
            names = self._motion_names + sorted(set(asset.aliases if asset else ()))
            raise InputError(f"character {self.name}: no motion {name!r} (it has {', '.join(names)})")
        return self._actions[key]

    def _choose(self, motion: str, asset: GltfAsset) -> str:
        if not motion:  # a user's file without a default: its first action
            if not self._actions:
                raise InputError(f"character {self.name}: the glTF file has no animation")
            motion = self._motion_names[0]
        act = self._action(motion, asset)
        _assign_action(act, self._animated)
        f0, f1 = act.frame_range
        self._frame0, self._span = float(f0), float(f1 - f0)
        first = self._raw(self._frame0)
        cyclic = self._span > 0 and np.allclose(first, self._raw(f1), atol=1e-4)
        dt = self._scene_fps / self.fps  # scene frames per sampled frame
        self.n_frames = max(1, int(round(self._span / dt)) + (0 if cyclic else 1))
        return motion

    def _scale_to(self, height: float | None, reference: str | None) -> None:
        if height is None:
            self._check_height()
            return
        if not (np.isfinite(height) and height > 0):
            raise InputError(f"character {self.name}: height must be positive, got {height}")
        if reference:
            _assign_action(self._action(reference), self._animated)
            ref_frame = self._action(reference).frame_range[0]
        else:
            ref_frame = self.scene.frame_start
        z = self._raw(ref_frame)[:, 2]
        self.root.scale = (height / (z.max() - z.min()),) * 3

    def _check_height(self) -> None:
        """Warn when the file's units, taken as metres, make an implausible person (a unit error)."""
        z = self._raw(self.scene.frame_start)[:, 2]
        fix = "pass --height 1.7 (metres) to scale it"
        line = height_hint(float(z.max() - z.min()), "m", f"character {self.name} (its units as metres)", fix, fix)
        if line:
            warn(line)

    def _place(self) -> None:
        """Centre the clip horizontally and find the clip-wide floor offset."""
        samples = np.unique(np.linspace(0, self.n_frames - 1, min(self.n_frames, PLACEMENT_SAMPLES))
                            .round().astype(int))
        raws = [self._raw(self._scene_frame(i)) for i in samples]
        centre = np.mean([r[:, :2].mean(axis=0) for r in raws], axis=0)
        self.root.location = (-centre[0], -centre[1], 0.0)
        self._clip_floor = min(float(r[:, 2].min()) for r in raws)

    # ----- evaluation --------------------------------------------------------
    def _scene_frame(self, frame: int) -> float:
        return self._frame0 + frame * self._scene_fps / self.fps

    def _raw(self, scene_frame: float) -> np.ndarray:
        """(V, 3) world vertices at ``scene_frame`` with the root as it is now (no grounding)."""
        whole = int(np.floor(scene_frame))
        self.scene.frame_set(whole, subframe=float(scene_frame - whole))
        verts, faces = _read_meshes(self._meshes, self.scene.view_layers[0].depsgraph)
        if self.faces is None:
            self.faces = faces
        elif len(faces) != len(self.faces):
            raise InputError(f"character {self.name}: its mesh topology changes between frames")
        return verts

    def _check(self, frame: int) -> int:
        if not 0 <= frame < self.n_frames:
            raise IndexError(f"character {self.name}/{self.motion}: frame {frame} not in 0..{self.n_frames - 1}")
        return int(frame)

    def vertices(self, frame: int) -> np.ndarray:
        """(V, 3) float, world (metres, Z up) at ``frame``, placed as the module docstring says."""
        self.root.location.z = 0.0
        verts = self._raw(self._scene_frame(self._check(frame)))
        floor = verts[:, 2].min() if self.grounding == "frame" else self._clip_floor
        verts[:, 2] -= floor
        self._last_floor = float(floor)
        return verts

    def pose_blender(self, frame: int) -> np.ndarray:
        """Pose the Blender scene at ``frame`` exactly as :meth:`vertices`; returns those vertices."""
        verts = self.vertices(frame)
        self.root.location.z = -self._last_floor
        self.scene.view_layers[0].update()
        return verts

    def blender_objects(self) -> list:
        """The drawn bpy mesh objects (for renderers that use the character's own scene)."""
        return list(self._meshes)

    def __repr__(self) -> str:
        return f"GltfCharacter({self.name!r}, motion={self.motion!r}, {self.n_frames} frames at {self.fps:g} fps)"
