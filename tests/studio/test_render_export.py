"""The .blend export opens in Blender with animated gobos, per-frame hulls, lights and camera."""

import numpy as np
import pytest

from calib.camera import Camera
from calib.virtual import CanonicalFrame
from recon.shadow import canonical_shadow
from studio.bench import standins
from studio.render.layout import default_layout
from studio.render.lights import LightSpec

pytestmark = pytest.mark.slow


def test_blend_export_round_trip(tmp_path):
    import bpy

    from studio.render.export import ExportFrame, export_blend
    from studio.render.scene import ShadowScene

    light = LightSpec(position=(-1.5, -1.2, 3.5), name="key")
    cam = Camera.look_at([1.2, -5.0, 1.7], [0.6, 0.6, 0.6], image_size=(64, 48))
    frames = []
    for i in range(3):
        g = np.array([0.2 * i, 0.0, 0.0])
        fr = CanonicalFrame(g, 1.75, n=32)
        v, f = standins.sphere_subject(g, 1.75, 12, 6)
        frames.append(ExportFrame(i, fr, {"key": canonical_shadow(v, f, fr, light.L).astype(np.uint8) * 255}, (v, f)))
    ss = ShadowScene(cam, default_layout(np.zeros(3), 1.75, light.L, cam.center), [light], samples=1)
    out = export_blend(tmp_path / "shot.blend", ss, frames)
    assert (tmp_path / "shot_textures" / "key" / "000002.png").is_file()

    bpy.ops.wm.open_mainfile(filepath=str(out))
    scene = bpy.context.scene
    names = set(bpy.data.objects.keys())
    assert {"floor", "bunny", "wall0", "wall1", "camera", "key", "gobo_key",
            "hull_000000", "hull_000002"} <= names
    assert scene.camera.name == "camera" and (scene.frame_start, scene.frame_end) == (0, 2)
    gobo = bpy.data.objects["gobo_key"]
    assert not gobo.visible_camera and gobo.visible_shadow
    node = gobo.data.materials[0].node_tree.nodes["Image Texture"]
    assert node.image.source == "SEQUENCE" and node.image_user.use_auto_refresh
    locs = []
    for i in range(3):
        scene.frame_set(i)
        locs.append(np.array(gobo.matrix_world.translation))
        shown = [bpy.data.objects[f"hull_{k:06d}"].hide_render for k in range(3)]
        assert shown == [k != i for k in range(3)]
    assert np.linalg.norm(locs[2] - locs[0]) > 0.1  # the gobo follows the subject
