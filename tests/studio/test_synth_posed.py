"""Poses outside the training set: a forward bend and raised arms on top of a MakeHuman motion."""
import json

import numpy as np
import pytest

from calib.errors import InputError
from studio.synth.characters import make_character
from studio.synth.makehuman import BodyParams, MakeHumanCharacter
from studio.synth.posed import PoseOffset, PosedCharacter, parse_pose, pose_perturbation
from tests.studio.test_makehuman_shape import still_motion


@pytest.fixture(scope="module")
def still():
    """The default body standing still in its rest pose (facing -Y, arms hanging in an A)."""
    return MakeHumanCharacter(BodyParams(), still_motion())


@pytest.fixture(scope="module")
def walk():
    """mh22 walking (cmu_35_01_walk) with bend=60,arms=120; ``walk.base`` is the unposed walk."""
    return make_character("makehuman:mh22", pose="bend=60,arms=120")


def _bones(c, *names) -> np.ndarray:
    """The vertices whose largest skin weight is on one of ``names``."""
    idx = [c.bone_names.index(n) for n in names]
    return np.isin(np.asarray(c._weights.argmax(axis=1)).ravel(), idx)


def test_parse_pose():
    assert parse_pose("bend=60,arms=120") == PoseOffset(60, 120)
    assert parse_pose(" arms = 90 ") == PoseOffset(arms_deg=90)
    assert parse_pose(None) is None and parse_pose(PoseOffset(5)) == PoseOffset(5)
    assert PoseOffset(60, 120).label == "bend=60,arms=120" and PoseOffset(arms_deg=12.5).label == "arms=12.5"
    assert parse_pose(PoseOffset(30, 45).label) == PoseOffset(30, 45)


@pytest.mark.parametrize("spec, token", [("bend=130", "bend=130"), ("bend=30,legs=3", "legs=3"),
                                         ("bend60", "bend60"), ("bend=x", "bend=x"), ("arms=-1", "arms=-1"),
                                         ("arms=181,bend=1", "arms=181"), ("bend=1,bend=2", "bend=2"),
                                         ("bend=nan", "bend=nan")])
def test_bad_pose_names_the_token(spec, token):
    with pytest.raises(InputError, match=f"'{token}'"):
        parse_pose(spec)


def test_pose_offset_validates():
    for kw in ({"bend_deg": 120.5}, {"arms_deg": -0.1}, {"bend_deg": float("inf")}):
        with pytest.raises(InputError, match="degrees"):
            PoseOffset(**kw)
    with pytest.raises(InputError, match="empty"):
        parse_pose(" ")


def test_zero_pose_is_the_motion_exactly(walk):
    zero = PosedCharacter(walk.base, "bend=0,arms=0")
    assert zero.name == "makehuman:mh22" and zero.perturbation is None
    for f in (0, 40):
        assert np.array_equal(zero.vertices(f), walk.base.vertices(f))


def test_bend_90_lowers_the_head_by_the_torso_and_moves_it_forward(still):
    rest = still.rest_vertices()
    head = rest[:, 2] > rest[:, 2].max() - 0.12                 # the top of the head
    hips = _bones(still, "root", "pelvis.L", "pelvis.R")
    torso = rest[head, 2].mean() - still.hip_height             # hip joints to the head
    v = PosedCharacter(still, "bend=90").vertices(0)
    drop = rest[head, 2].mean() - v[head, 2].mean()
    forward = (v[hips, 1].mean() - v[head, 1].mean()) - (rest[hips, 1].mean() - rest[head, 1].mean())
    assert 0.75 * torso < drop < 1.1 * torso, (drop, torso)
    assert 0.5 * torso < forward < torso, (forward, torso)      # towards -Y, the way the body faces
    legs = rest[:, 2] < 0.5 * still.hip_height
    assert np.abs(v[legs] - rest[legs]).max() < 1e-6            # the legs stay (a few tiny spine weights)
    np.testing.assert_allclose(v[:, 0], rest[:, 0], atol=1e-9)  # a bend in the sagittal plane


def test_arms_raise_sideways_from_the_walk(walk):
    base = walk.base.vertices(0)
    hands = _bones(walk.base, "wrist.L", "wrist.R")
    shoulders = base[_bones(walk.base, "upperarm01.L", "upperarm01.R"), 2].max()
    level = PosedCharacter(walk.base, "arms=90").vertices(0)
    assert abs(level[hands, 2].mean() - shoulders) < 0.1        # 90: held out level
    assert np.abs(level[hands, 0] - np.median(base[:, 0])).min() > 0.45  # sideways, out to the arm's length
    up = PosedCharacter(walk.base, "arms=180").vertices(0)
    assert up[hands, 2].min() > base[:, 2].max()                # 180: the hands above the head's top
    assert up[hands, 2].mean() > shoulders + 0.3


def test_perturbation_bones_and_signs(still):
    p = pose_perturbation(still.bone_names, PoseOffset(90, 180))
    row = dict(zip(still.bone_names, p))
    assert np.isclose(sum(row[b][0] for b in ("spine05", "spine04", "spine03", "spine02", "spine01")), np.pi / 2)
    assert np.isclose(sum(row[f"{b}.L"][1] for b in ("clavicle", "shoulder01", "upperarm01")), -np.pi)
    assert np.isclose(p[:, 0].sum(), np.pi / 2) and np.isclose(p[:, 1].sum(), 0.0)  # the arms mirror
    assert not p[:, 2].any() and not row["root"].any()


def test_feet_stay_on_the_floor_through_the_walk(walk):
    deep = PosedCharacter(walk.base, "bend=120,arms=180")
    for f in range(0, walk.n_frames, 4):
        low = walk.base.vertices(f)[:, 2].min()
        for c in (walk, deep):
            posed = c.vertices(f)[:, 2].min()
            assert min(0.0, low) - 1e-9 <= posed <= low + 1e-9  # the feet are the motion's
            if abs(low) < 0.02:
                assert abs(posed) < 0.02


class _Sinking:
    """A stand-in body whose posed vertices reach 0.1 m under its feet (which are on z = 0)."""

    name, motion, fps, n_frames = "makehuman:stub", "still", 30.0, 2
    bone_names = ["root", "spine05", "spine04", "spine03", "spine02", "spine01", "clavicle.L", "shoulder01.L",
                  "upperarm01.L", "clavicle.R", "shoulder01.R", "upperarm01.R"]
    faces = np.array([[0, 1, 2]])

    def vertices(self, frame):
        return np.array([[0.0, 0, 0], [0.1, 0, 0], [0, 0, 1.7]])

    def pose_vertices(self, frame, perturb):
        return np.array([[0.0, 0, 0], [0.1, 0, 0], [0, -0.5, -0.1]])


def test_a_pose_reaching_under_the_feet_is_lifted():
    v = PosedCharacter(_Sinking(), "bend=120").vertices(0)
    np.testing.assert_allclose(v[:, 2], [0.1, 0.1, 0.0], atol=1e-12)


def test_make_character_pose(walk):
    assert isinstance(walk, PosedCharacter) and walk.pose == PoseOffset(60, 120)
    assert walk.name == "makehuman:mh22+bend=60,arms=120" and walk.motion == "cmu_35_01_walk"
    assert walk.faces is walk.base.faces and walk.n_frames == walk.base.n_frames
    with pytest.raises(InputError, match="makehuman body"):
        make_character("CesiumMan", pose="bend=30")


def test_sequence_records_the_pose(walk, tmp_path):
    from studio.synth.ring import RingSpec
    from studio.synth.sequence import SequenceSpec, write_sequence

    out = tmp_path / "seq"
    write_sequence(out, walk, SequenceSpec(frames=1, ring=RingSpec(n=2, image_size=(32, 24)), rgb_cameras=()))
    for path in (out / "sequence.json", out / "truth" / "subject.json"):
        meta = json.loads(path.read_text())
        assert meta["character"] == "makehuman:mh22+bend=60,arms=120"
        assert meta["pose"] == {"bend_deg": 60.0, "arms_deg": 120.0}


def test_cli_pose_option(tmp_path, capsys):
    from studio.cli import main

    assert main(["synth", "sequence", str(tmp_path / "bad"), "--pose", "bend=30,legs=3"]) == 1
    assert "--pose" in capsys.readouterr().err and not (tmp_path / "bad").exists()
    assert main(["synth", "sequence", str(tmp_path / "glb"), "--pose", "bend=30"]) == 1
    assert "makehuman body" in capsys.readouterr().err
