"""The canonical shadow as a "gobo": an alpha-textured quad between the light and the subject.

The quad faces the light and holds the canonical shadow texture (255 = occluder). It is
hidden from every ray but shadow rays, so it is invisible to the camera and only
blocks light. Its size follows similar triangles (docs/design.md,
:meth:`calib.virtual.CanonicalFrame.gobo_corners`), so any distance from the light
casts the same hard shadow; it sits in front of the whole subject so that contact
shadows at the feet survive.
"""

from __future__ import annotations

import numpy as np

from calib.errors import InputError
from calib.virtual import CanonicalFrame
from studio.render.bpyutil import link, node_tree_of, set_mesh_data

# the unit quad in texture order (top-left, top-right, bottom-right, bottom-left) and its UVs
QUAD = np.array([[-0.5, 0.5, 0], [0.5, 0.5, 0], [0.5, -0.5, 0], [-0.5, -0.5, 0]], float)
QUAD_UV = np.array([[0, 1], [1, 1], [1, 0], [0, 0]], float)
MIN_FRACTION = 0.2


def gobo_distance(frame: CanonicalFrame, light) -> float:
    """Metres from ``light`` (3,) world to the gobo: just in front of the subject.

    Every point of the subject lies within ``side / 2`` of the body centre O (the texture
    square frames it), so ``|O - L| - side / 2`` keeps the whole subject behind the gobo
    while keeping it as close to the subject as possible (so soft shadows stay close to
    the true penumbra). Never closer to the light than ``MIN_FRACTION * |O - L|``.
    """
    dist = float(np.linalg.norm(frame.center - np.asarray(light, float)))
    return max(dist - 0.5 * frame.side, MIN_FRACTION * dist)


def gobo_matrix(frame: CanonicalFrame, light, distance: float) -> np.ndarray:
    """(4, 4) float: world from the unit quad :data:`QUAD`; it lands on ``frame.gobo_corners``.

    Uniform scale (the quad's side), local +Z toward the light.
    """
    cam = frame.camera(light)
    L = np.asarray(light, float)
    side = frame.side * distance / np.linalg.norm(frame.center - L)
    right, down, forward = cam.R
    M = np.eye(4)
    M[:3, 0], M[:3, 1], M[:3, 2] = right * side, -down * side, -forward * side
    M[:3, 3] = L + distance * forward
    return M


def texture_rgba(texture) -> np.ndarray:
    """(N, N) uint8 or float canonical shadow (255 / 1.0 = occluder, row 0 at the top) ->
    (N * N * 4,) float32 Blender pixels (rows bottom-up, occupancy in R, G, B and A)."""
    t = np.asarray(texture)
    if t.ndim != 2 or t.shape[0] != t.shape[1]:
        raise InputError(f"canonical shadow texture must be a square single-channel image, got shape {t.shape}")
    occ = t.astype(np.float32) / (255.0 if t.dtype == np.uint8 else 1.0)
    occ = np.clip(occ[::-1], 0.0, 1.0)
    return np.repeat(occ[..., None], 4, axis=2).ravel()


def gobo_material(name: str, image):
    """Transparent where the texture is 0, opaque (black) where it is 1; linear interpolation."""
    import bpy

    mat = bpy.data.materials.new(name)
    nt = node_tree_of(mat)
    nt.nodes.clear()
    tex = nt.nodes.new("ShaderNodeTexImage")
    tex.image = image
    tex.interpolation = "Linear"
    tex.extension = "CLIP"
    clear = nt.nodes.new("ShaderNodeBsdfTransparent")
    block = nt.nodes.new("ShaderNodeBsdfDiffuse")
    block.inputs["Color"].default_value = (0, 0, 0, 1)
    mix = nt.nodes.new("ShaderNodeMixShader")
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    nt.links.new(tex.outputs["Color"], mix.inputs["Fac"])
    nt.links.new(clear.outputs["BSDF"], mix.inputs[1])
    nt.links.new(block.outputs["BSDF"], mix.inputs[2])
    nt.links.new(mix.outputs["Shader"], out.inputs["Surface"])
    return mat


def shadow_only(obj) -> None:
    """Hide ``obj`` from every ray type except shadow rays (camera included)."""
    obj.visible_camera = False
    obj.visible_diffuse = False
    obj.visible_glossy = False
    obj.visible_transmission = False
    obj.visible_volume_scatter = False
    obj.visible_shadow = True


def new_gobo(scene, name: str, n: int, collection=None):
    """A gobo object (unit quad with UVs, shadow-only) with its own N x N float image."""
    import bpy

    image = bpy.data.images.new(f"{name}_texture", n, n, alpha=True, float_buffer=True)
    image.colorspace_settings.name = "Non-Color"
    mesh = bpy.data.meshes.new(name)
    set_mesh_data(mesh, QUAD, [[0, 1, 2], [0, 2, 3]])
    uv = mesh.uv_layers.new(name="UVMap")
    uv.data.foreach_set("uv", QUAD_UV[[0, 1, 2, 0, 2, 3]].ravel().astype(np.float32))
    mesh.materials.append(gobo_material(f"{name}_material", image))
    obj = bpy.data.objects.new(name, mesh)
    shadow_only(obj)
    return link(scene, obj, collection)


def update_gobo(obj, frame: CanonicalFrame, light, texture, distance: float | None = None) -> float:
    """Put the gobo ``obj`` for ``frame`` and ``light`` (3,) and load ``texture`` (N, N); return its distance."""
    from mathutils import Matrix

    image = obj.data.materials[0].node_tree.nodes["Image Texture"].image
    n = np.asarray(texture).shape[0]
    if tuple(image.size) != (n, n):
        image.scale(n, n)
    image.pixels.foreach_set(texture_rgba(texture))
    image.update()
    d = gobo_distance(frame, light) if distance is None else float(distance)
    obj.matrix_world = Matrix(gobo_matrix(frame, light, d).tolist())
    return d
