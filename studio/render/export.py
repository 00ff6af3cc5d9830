"""``.blend`` export: the built scene with per-frame animation an artist can open in Blender.

From a :class:`~studio.render.scene.ShadowScene` (receivers, camera, lights, gobos):

- each gobo gets an image-sequence texture (PNG files written beside the .blend, paths
  relative) and keyed transforms (location, rotation, scale per frame);
- each frame's hull is its own shadow-only mesh object, shown only on its frame
  (keyed ``hide_render`` / ``hide_viewport``), in a "hulls" collection;
- lights are keyed per frame too; the camera is the render camera.

The timeline runs over the sequence's frame indices (scene frame = sequence frame).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from calib.fileio import check_writable, write_image_atomic
from calib.virtual import CanonicalFrame
from studio.render.bpyutil import diffuse_material, mesh_object
from studio.render.gobo import shadow_only
from studio.render.lights import LightSpec


@dataclass
class ExportFrame:
    """One frame to export: its index, canonical frame, per-light textures (N, N) uint8, hull, lights."""

    index: int
    frame: CanonicalFrame
    textures: dict[str, np.ndarray]
    hull: tuple[np.ndarray, np.ndarray] | None = None
    lights: list[LightSpec] | None = None


def _key_transform(obj, frame: int) -> None:
    for path in ("location", "rotation_euler", "scale"):
        obj.keyframe_insert(path, frame=frame)


def _key_visible_only_on(obj, frame: int) -> None:
    """Key ``obj`` visible on ``frame`` only (hidden on the frames either side; booleans hold)."""
    for f, hidden in ((frame - 1, True), (frame, False), (frame + 1, True)):
        obj.hide_render = obj.hide_viewport = hidden
        obj.keyframe_insert("hide_render", frame=f)
        obj.keyframe_insert("hide_viewport", frame=f)


def _image_sequence(path: Path, first: int, count: int, node) -> None:
    import bpy

    img = bpy.data.images.load(str(path), check_existing=False)
    img.source = "SEQUENCE"
    img.colorspace_settings.name = "Non-Color"
    node.image = img
    iu = node.image_user
    iu.frame_start = first
    iu.frame_offset = first - 1
    iu.frame_duration = count
    iu.use_auto_refresh = True
    iu.use_cyclic = False


def export_blend(path, ss, frames: list[ExportFrame], force: bool = False) -> Path:
    """Write ``ss``'s scene animated over ``frames`` to ``path`` (.blend) and its textures beside it."""
    import bpy

    path = check_writable(Path(path), force).resolve()
    tex_dir = path.parent / f"{path.stem}_textures"
    scene = ss.scene
    idx = [fr.index for fr in frames]
    first, last = min(idx), max(idx)
    scene.frame_start, scene.frame_end = first, last
    for gobo, spec in zip(ss.gobos, ss.lights):
        for fr in frames:
            write_image_atomic(tex_dir / spec.name / f"{fr.index:06d}.png", fr.textures[spec.name], force=True)
    hulls = bpy.data.collections.new("hulls")
    scene.collection.children.link(hulls)
    mat = diffuse_material("hull_export_material")
    for fr in frames:
        ss.set_frame(fr.frame, fr.textures, None, fr.lights)
        for gobo in ss.gobos:
            gobo.rotation_mode = "XYZ"
            _key_transform(gobo, fr.index)
        for light in ss.light_objs:
            light.keyframe_insert("location", frame=fr.index)
            light.data.keyframe_insert("energy", frame=fr.index)
        if fr.hull is not None:
            obj = mesh_object(scene, f"hull_{fr.index:06d}", *fr.hull, material=mat, collection=hulls)
            shadow_only(obj)
            _key_visible_only_on(obj, fr.index)
    for gobo, spec in zip(ss.gobos, ss.lights):
        node = gobo.data.materials[0].node_tree.nodes["Image Texture"]
        _image_sequence(tex_dir / spec.name / f"{first:06d}.png", first, last - first + 1, node)
        gobo.hide_render = False
    ss.hull_obj.hide_render = True
    for light in ss.light_objs:
        light.hide_render = False
    scene.frame_set(first)
    bpy.ops.wm.save_as_mainfile(filepath=str(path), check_existing=False, relative_remap=True, copy=True)
    return path
