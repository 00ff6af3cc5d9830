import numpy as np
import pytest

from calib.errors import InputError

pytest.importorskip("bpy")

from studio.synth.character import Character  # noqa: E402
from studio.synth.gltf import GltfCharacter, _read_meshes  # noqa: E402


@pytest.fixture(scope="module")
def cesium():
    return GltfCharacter("CesiumMan")


def test_cesium_man_is_a_character_standing_at_the_origin(cesium):
    assert isinstance(cesium, Character)
    assert cesium.name == "CesiumMan" and cesium.motion == "walk" and cesium.fps == 24
    assert cesium.faces.dtype == np.int64 and cesium.faces.shape[1] == 3
    assert cesium.n_frames == 48  # a 2 s loop at 24 fps; its last key repeats the first
    tops, centres = [], []
    for f in (0, 11, 23, 47):
        v = cesium.vertices(f)
        assert v.shape[1] == 3 and np.isfinite(v).all()
        assert cesium.faces.max() < len(v)
        assert v[:, 2].min() == pytest.approx(0.0, abs=1e-9)  # grounding "frame"
        tops.append(v[:, 2].max())
        centres.append(v[:, :2].mean(axis=0))
    assert 1.4 < min(tops) and max(tops) < 1.6  # metres, as authored
    assert np.abs(centres).max() < 0.15  # in place, centred on the origin


def test_frames_outside_the_clip_are_refused(cesium):
    with pytest.raises(IndexError):
        cesium.vertices(cesium.n_frames)


def test_pose_blender_matches_vertices(cesium):
    v = cesium.pose_blender(17)
    shown, faces = _read_meshes(cesium.blender_objects(), cesium.scene.view_layers[0].depsgraph)
    np.testing.assert_allclose(shown, v, atol=1e-6)
    np.testing.assert_array_equal(faces, cesium.faces)


def test_robot_motions_scaled_to_a_person():
    walk = GltfCharacter("RobotExpressive", "walking")
    dance = GltfCharacter("robotexpressive", "Dance")  # a second import of the same file
    assert walk.motion == "walking" and dance.n_frames > walk.n_frames
    h = [walk.vertices(f)[:, 2].max() for f in range(0, walk.n_frames, 5)]
    assert 1.5 < np.mean(h) < 1.9
    assert not np.allclose(walk.vertices(3), dance.vertices(3))


def test_clip_grounding_keeps_vertical_motion():
    run = GltfCharacter("RobotExpressive", "Running", grounding="clip")
    lows = [run.vertices(f)[:, 2].min() for f in range(run.n_frames)]
    assert min(lows) == pytest.approx(0.0, abs=1e-9) and max(lows) > 0.05  # airborne frames


def test_bad_names_are_one_line_input_errors():
    with pytest.raises(InputError, match="no motion 'Moonwalk'.*Walking"):
        GltfCharacter("RobotExpressive", "Moonwalk")
    with pytest.raises(InputError, match="not a shipped glTF character"):
        GltfCharacter("Nobody")
    with pytest.raises(InputError, match="no such glTF file"):
        GltfCharacter("/nonexistent/x.glb")
