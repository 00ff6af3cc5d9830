"""BVH parsing, channel orders, and retargeted walks on the MakeHuman body."""
import numpy as np
import pytest

from calib.errors import InputError
from studio.synth.bvh import read_bvh
from studio.synth.makehuman import BodyParams, MakeHumanCharacter, load_motion, motion_names

TWO_JOINTS = """HIERARCHY
ROOT Hips
{{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition {order}
  JOINT Arm
  {{
    OFFSET 1 0 0
    CHANNELS 3 {order}
    End Site
    {{
      OFFSET 1 0 0
    }}
  }}
}}
MOTION
Frames: 2
Frame Time: 0.5
0 0 0 0 0 0 0 0 0
1 2 3 {root} {arm}
"""


def test_parse_channel_orders(tmp_path):
    from scipy.spatial.transform import Rotation
    for order, letters in (("Zrotation Yrotation Xrotation", "ZYX"), ("Xrotation Yrotation Zrotation", "XYZ")):
        path = tmp_path / f"{letters}.bvh"
        path.write_text(TWO_JOINTS.format(order=order, root="10 20 30", arm="0 0 90"))
        b = read_bvh(path)
        assert b.names == ("Hips", "Arm", "Arm_end") and b.fps == 2.0
        g = b.global_rotations()
        r_root = Rotation.from_euler(letters, [10, 20, 30], degrees=True).as_matrix()
        r_arm = Rotation.from_euler(letters, [0, 0, 90], degrees=True).as_matrix()
        np.testing.assert_allclose(g[1, 1], r_root @ r_arm, atol=1e-12)
        np.testing.assert_allclose(b.root_translation()[1], [1, 2, 3])
        np.testing.assert_allclose(b.rest_positions()[2], [2, 0, 0])


def test_bad_bvh_is_one_line_error(tmp_path):
    path = tmp_path / "broken.bvh"
    path.write_text("HIERARCHY\nROOT Hips\n{\n OFFSET 0 0\n")
    with pytest.raises(InputError, match="broken.bvh"):
        read_bvh(path)
    unknown = tmp_path / "unknown.bvh"
    unknown.write_text(TWO_JOINTS.format(order="Xrotation Yrotation Zrotation", root="0 0 0", arm="0 0 0"))
    with pytest.raises(InputError, match="unknown BVH skeleton"):
        load_motion(str(unknown))


def test_shipped_motions_load():
    names = motion_names()
    assert {"cmu_35_01_walk", "mh_walk1", "cmu_03_01_walk_daz", "cmu_09_01_run"} <= set(names)
    m = load_motion("cmu_35_01_walk")
    assert m.fps == 30.0 and m.n_frames > 60


@pytest.mark.parametrize("motion", ["cmu_35_01_walk", "cmu_03_01_walk_daz", "mh_walk1"])
def test_walk_alternates_feet_and_stays_on_floor(motion):
    c = MakeHumanCharacter(BodyParams(), motion, root_motion=False)
    foot_l, foot_r = (c.bone_names.index(b) for b in ("foot.L", "foot.R"))
    rows = c._weights.tocsc()
    feet = [rows[:, b].toarray().ravel() > 0.5 for b in (foot_l, foot_r)]
    ahead, lowest = [], []
    for f in range(c.n_frames):
        v = c.vertices(f)
        ahead.append(v[feet[0], 1].mean() - v[feet[1], 1].mean())   # along Y (walking axis)
        lowest.append(v[:, 2].min())
    ahead = np.asarray(ahead)
    assert ahead.max() > 0.2 and ahead.min() < -0.2               # each foot leads in turn
    assert np.median(np.abs(lowest)) < 0.05                        # feet near the floor
