"""Small bpy helpers: an empty scene, mesh objects from numpy arrays, plain materials.

Every function imports bpy itself, so this module imports without Blender.
"""

from __future__ import annotations

import os
import sys
from contextlib import contextmanager

import numpy as np

from studio.interrupts import native_call


def new_scene(name: str = "studio"):
    """Reset Blender to an empty factory state and return its one scene, renamed ``name``.

    The world is black (no ambient light) unless a caller sets it.
    """
    import bpy

    with native_call():  # it registers the add-ons, in Python: an interrupt there is lost (studio.interrupts)
        bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.name = name
    world = bpy.data.worlds.new("world")
    node_tree_of(world)
    bg = world.node_tree.nodes.get("Background")
    bg.inputs["Color"].default_value = (0.0, 0.0, 0.0, 1.0)
    bg.inputs["Strength"].default_value = 0.0
    scene.world = world
    return scene


def node_tree_of(idblock):
    """The node tree of a material or world (Blender 5 always has one; older ones need use_nodes)."""
    if idblock.node_tree is None:
        idblock.use_nodes = True
    return idblock.node_tree


def link(scene, obj, collection=None):
    """Link ``obj`` into ``collection`` (default: the scene's master collection); return it."""
    (collection or scene.collection).objects.link(obj)
    return obj


def set_mesh_data(mesh, vertices, faces) -> None:
    """Replace ``mesh``'s geometry: (V, 3) float vertices, world or local; (F, 3) int faces."""
    v = np.asarray(vertices, np.float32).reshape(-1, 3)
    f = np.asarray(faces, np.int32).reshape(-1, 3)
    mesh.clear_geometry()
    mesh.vertices.add(len(v))
    mesh.vertices.foreach_set("co", v.ravel())
    mesh.loops.add(f.size)
    mesh.loops.foreach_set("vertex_index", f.ravel())
    mesh.polygons.add(len(f))
    mesh.polygons.foreach_set("loop_start", np.arange(0, f.size, 3, dtype=np.int32))
    mesh.update(calc_edges=True)
    mesh.validate(verbose=False)


def mesh_object(scene, name: str, vertices, faces, material=None, collection=None):
    """A new mesh object from (V, 3) float vertices and (F, 3) int faces, linked to ``scene``."""
    import bpy

    mesh = bpy.data.meshes.new(name)
    set_mesh_data(mesh, vertices, faces)
    obj = bpy.data.objects.new(name, mesh)
    if material is not None:
        mesh.materials.append(material)
    return link(scene, obj, collection)


def diffuse_material(name: str, color=(0.8, 0.8, 0.8)):
    """A plain diffuse material (Principled BSDF, roughness 1, no specular) of ``color`` (linear RGB)."""
    import bpy

    mat = bpy.data.materials.new(name)
    bsdf = node_tree_of(mat).nodes.get("Principled BSDF")
    bsdf.inputs["Base Color"].default_value = (*color, 1.0)
    bsdf.inputs["Roughness"].default_value = 1.0
    bsdf.inputs["Specular IOR Level"].default_value = 0.0
    mat.diffuse_color = (*color, 1.0)
    return mat


def emission_material(name: str, color=(1.0, 1.0, 1.0), strength: float = 1.0):
    """A material that only emits ``color`` (linear RGB) at ``strength``."""
    import bpy

    mat = bpy.data.materials.new(name)
    nt = node_tree_of(mat)
    nt.nodes.clear()
    em = nt.nodes.new("ShaderNodeEmission")
    em.inputs["Color"].default_value = (*color, 1.0)
    em.inputs["Strength"].default_value = strength
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    nt.links.new(em.outputs["Emission"], out.inputs["Surface"])
    return mat


def uv_sphere(center, radius: float, n_lon: int = 24, n_lat: int = 12):
    """((V, 3) float, world; (F, 3) int): a closed triangulated UV sphere."""
    c = np.asarray(center, float)
    theta = np.linspace(0, np.pi, n_lat + 1)[1:-1]
    phi = np.linspace(0, 2 * np.pi, n_lon, endpoint=False)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    ring = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1).reshape(-1, 3)
    verts = np.vstack([[0, 0, 1], ring, [0, 0, -1]]) * radius + c
    faces = []
    n_r = n_lat - 1
    for j in range(n_lon):
        k = (j + 1) % n_lon
        faces.append([0, 1 + j, 1 + k])
        for i in range(n_r - 1):
            a, b = 1 + i * n_lon + j, 1 + i * n_lon + k
            faces += [[a, a + n_lon, b], [b, a + n_lon, b + n_lon]]
        base, bottom = 1 + (n_r - 1) * n_lon, len(verts) - 1
        faces.append([base + j, bottom, base + k])
    return verts, np.asarray(faces, np.int64)


@contextmanager
def quiet_stdout():
    """Silence Blender's own log lines (importer, renderer), which it writes to file descriptor 1."""
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)
