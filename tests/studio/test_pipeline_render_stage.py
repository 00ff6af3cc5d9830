import json

import numpy as np

from calib.fileio import write_json_atomic
from studio.pipeline.render_stage import nested_means


def test_an_iou_over_nothing_is_null_and_left_out_of_the_means(tmp_path):
    nan = float("nan")
    records = [{"iou": {"key": {"canonical": {"floor": 0.8, "wall1": nan}}}},
               {"iou": {"key": {"canonical": {"floor": 0.6, "wall1": nan}}}},
               {"iou": {"key": {"canonical": {"floor": nan, "wall1": nan}}}}]
    means = nested_means(records, "iou")["key"]["canonical"]
    assert np.isclose(means["floor"], 0.7) and means["wall1"] is None
    write_json_atomic(tmp_path / "r.json", {"frames": records, "mean_iou": nested_means(records, "iou")})
    saved = json.loads((tmp_path / "r.json").read_text())
    assert saved["frames"][0]["iou"]["key"]["canonical"]["wall1"] is None


def _order_scene(root):
    """A 3-camera ring at 64x48 around a capsule person, with the floor in calib.json: the built Scene."""
    from studio.pipeline.scene import SceneRequest, build_scene
    from tests.recon.shapes import capsule_person, ring_cameras
    from tests.studio.sequence_helpers import write_mask_sequence

    meshes = [capsule_person(g=(0.4 * f, 0.0)) for f in range(2)]
    write_mask_sequence(root, ring_cameras(3, image_size=(64, 48)), meshes)
    return build_scene(SceneRequest(seq_dir=root))


def _shadows(scene, f):
    """Frame ``f``'s casters as the render stage gets them: the capsule person's mesh, and its
    canonical shadow on its own canonical frame as the gobo."""
    from calib.virtual import CanonicalFrame
    from recon.shadow import canonical_shadow
    from studio.pipeline.render_stage import FrameShadows
    from tests.recon.shapes import capsule_person

    v, faces = capsule_person(g=(0.4 * f, 0.0), arm_raise=0.3 + 0.5 * f)
    frame = CanonicalFrame(np.array([0.4 * f, 0.0, 0.0]), 1.75, n=32, up=scene.up)
    tex = canonical_shadow(v, faces, frame, scene.lights[0].L).astype(np.uint8) * 255
    return FrameShadows((v, faces), {"canonical": (frame, {scene.lights[0].name: tex})})


def test_a_frame_renders_the_same_first_or_second(tmp_path):
    """The first frame rendered once had brighter ``none`` and ``hull`` images (mean 156 against
    142) and a different bunny shadow: those variants kept the lights where the scene was built,
    later frames where the previous frame's gobo put them. Two frames rendered in both orders,
    on one layout, must give the same plates."""
    import cv2

    from studio.pipeline.render_stage import RenderConfig, run_render_stage, scene_layout
    from studio.render.presets import quality

    scene = _order_scene(tmp_path / "seq")
    a, b = _shadows(scene, 0), _shadows(scene, 1)
    cfg = RenderConfig(quality("tiny", samples=2), masks=False, texture_size=32)
    layout = scene_layout(scene, cfg, a, cfg.quality.render_camera(scene.seq.rig[scene.mono]))
    write_json_atomic(tmp_path / "layout.json", layout.to_json())
    cfg.scene_json = tmp_path / "layout.json"  # one layout for both orders (it follows the first frame)
    run_render_stage(scene, cfg, {0: a, 1: b}, tmp_path / "ab")
    run_render_stage(scene, cfg, {0: b, 1: a}, tmp_path / "ba")

    def plate(run, v, f):
        return cv2.imread(str(tmp_path / run / v / "plate" / f"{f:06d}.png")).astype(float)

    for v in cfg.variants:
        for first, second in ((("ab", 0), ("ba", 1)), (("ba", 0), ("ab", 1))):
            got, want = plate(first[0], v, first[1]), plate(second[0], v, second[1])
            assert np.abs(got - want).mean() < 0.25, (v, first, second, got.mean(), want.mean())
    assert plate("ab", "hull", 0).mean() < plate("ab", "none", 0).mean() - 1  # the renders show the shadow
    assert np.abs(plate("ab", "canonical", 0) - plate("ab", "canonical", 1)).mean() > 1  # frames differ
