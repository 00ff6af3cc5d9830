"""Linear blend skinning of the MakeHuman body: analytic FK, a raised arm, perturbations."""
import numpy as np

from studio.synth.makehuman import BodyParams, MakeHumanCharacter
from studio.synth.makehuman.skinning import axis_angle_matrices, forward_kinematics, skin
from tests.studio.test_makehuman_shape import still_motion

import scipy.sparse as sp


def test_forward_kinematics_two_bone_chain():
    heads = np.array([[0.0, 0, 0], [1.0, 0, 0]])
    local = np.stack([np.eye(3), axis_angle_matrices(np.array([[0, 0, np.pi / 2]]))[0]])
    t = forward_kinematics(local, heads, np.array([-1, 0]), np.zeros(3))
    w = sp.csr_matrix(np.array([[0.0, 1.0]]))
    out = skin(w, np.array([[2.0, 0, 0]]), t)          # tip of bone 1 rotates about (1, 0, 0)
    np.testing.assert_allclose(out, [[1.0, 1.0, 0.0]], atol=1e-12)


def test_raised_arm_deforms_cleanly():
    c = MakeHumanCharacter(BodyParams(clothes=("male_casualsuit04", "shoes01")), still_motion())
    rest = c.rest_vertices()
    perturb = np.zeros((len(c.bone_names), 3))
    perturb[c.bone_names.index("upperarm01.L"), 1] = -np.radians(110)   # about -Y (forward): up
    v = c.pose_vertices(0.0, perturb)
    pivot = c._heads[c.bone_names.index("upperarm01.L")]
    move = np.linalg.norm(v - rest, axis=1)
    moved = move > 1e-6
    reach = np.linalg.norm(rest[moved] - pivot, axis=1)        # shoulder to fingertips at most
    assert reach.max() < 0.8
    assert move.max() < 2 * reach.max()                         # nothing flies off
    assert np.all(move[moved] <= 2 * reach + 1e-9)
    assert v[:, 2].max() > rest[:, 2].max() + 0.1          # the hand now rises above the head
    legs = rest[:, 2] < 0.5
    assert move[legs].max() < 1e-9                           # the legs do not move


def test_fractional_frames_interpolate():
    c = MakeHumanCharacter(BodyParams(), "mh_walk1", root_motion=False)
    a, b, mid = c.vertices(3), c.vertices(4), c.pose_vertices(3.5)
    assert np.abs(mid - (a + b) / 2).max() < 0.2 * np.abs(b - a).max() + 1e-3
    np.testing.assert_allclose(c.pose_vertices(3.0), a, atol=1e-9)
