"""Reshaped proportions: bone length and girth scales of the rest pose."""
import numpy as np
import pytest
import scipy.sparse as sp

from studio.synth.makehuman import BodyParams, MakeHumanCharacter
from studio.synth.makehuman.proportions import (PART_RANGES, Proportions, bone_part, reshape_rest,
                                                sample_proportions)
from tests.studio.test_makehuman_shape import still_motion


def two_bone_chain():
    """A vertical chain: bone 0 at the origin pointing +z to bone 1 at (0, 0, 1)."""
    heads = np.array([[0.0, 0, 0], [0, 0, 1]])
    parents = np.array([-1, 0])
    rest = np.array([[0.1, 0, 0.5], [0.2, 0, 1.5]])
    weights = sp.csr_matrix(np.eye(2))
    return rest, weights, heads, parents, ["spine05", "head"]


def test_length_scales_along_the_bone_and_girth_across():
    rest, w, heads, parents, names = two_bone_chain()
    props = Proportions({"torso": (2.0, 1.0), "head": (1.0, 1.0)})
    new, new_heads = reshape_rest(rest, w, heads, parents, names, props)
    np.testing.assert_allclose(new_heads, [[0, 0, 0], [0, 0, 2]])
    np.testing.assert_allclose(new, [[0.1, 0, 1.0], [0.2, 0, 2.5]])  # the child follows its joint
    props = Proportions({"torso": (1.0, 3.0), "head": (1.0, 1.0)})
    new, new_heads = reshape_rest(rest, w, heads, parents, names, props)
    np.testing.assert_allclose(new, [[0.3, 0, 0.5], [0.2, 0, 1.5]])


def test_identity_and_uniform_scale_of_the_makehuman_body():
    base = MakeHumanCharacter(BodyParams(), still_motion())
    args = (base._weights, base._heads, base._parents, base.bone_names)
    same, heads = reshape_rest(base._rest, *args, Proportions.identity())
    np.testing.assert_allclose(same, base._rest, atol=1e-9)
    # every part scaled by s about the root joint is a similarity: skin weights sum to 1
    s = 1.3
    big, heads = reshape_rest(base._rest, *args, Proportions({p: (s, s) for p in PART_RANGES}))
    root = base._heads[0]
    np.testing.assert_allclose(big, root + s * (base._rest - root), atol=1e-6)
    np.testing.assert_allclose(heads, root + s * (base._heads - root), atol=1e-9)


def test_a_bigger_head_makes_a_taller_body_on_the_floor():
    plain = MakeHumanCharacter(BodyParams(), still_motion())
    big_head = Proportions({**Proportions.identity().scales, "head": (1.8, 1.8)})
    c = MakeHumanCharacter(BodyParams(), still_motion(), proportions=big_head)
    assert np.isclose(c.rest_vertices()[:, 2].min(), 0.0, atol=1e-9)
    # a head about 0.22 m tall, 80% bigger
    assert 0.1 < c.height - plain.height < 0.3, (plain.height, c.height)


def test_sampled_proportions_stay_in_their_ranges_and_are_seeded():
    a = sample_proportions(np.random.default_rng(7))
    assert a == sample_proportions(np.random.default_rng(7))
    for part, (length, girth) in PART_RANGES.items():
        lo, gi = a.scales[part]
        assert length[0] <= lo <= length[1]
        assert gi == lo if girth is None else girth[0] <= gi <= girth[1]


@pytest.mark.parametrize("name,part", [("head", "head"), ("neck02", "neck"), ("upperarm01.L", "arm"),
                                       ("wrist.R", "hand"), ("lowerleg02.L", "leg"), ("foot.R", "foot"),
                                       ("spine03", "torso"), ("clavicle.L", "torso"), ("root", "torso")])
def test_bone_parts(name, part):
    assert bone_part(name) == part
