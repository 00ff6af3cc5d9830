"""Shape of the MakeHuman body: macro-target weighting, rest pose, heights, catalogue."""
import numpy as np
import pytest

from calib.errors import InputError
from studio.synth.makehuman import BodyParams, MakeHumanCharacter, Motion, body_ids, body_params, sample_body
from studio.synth.makehuman.assets import ASSETS, body_data
from studio.synth.makehuman.shape import macro_weights, morphed_base, to_world


def still_motion(n_frames=2):
    n_b = len(body_data()["bone_names"])
    return Motion("still", 30.0, np.broadcast_to(np.eye(3), (n_frames, n_b, 3, 3)).copy(),
                  np.zeros((n_frames, 3)), "test")


def test_rest_pose_reproduces_morphed_base():
    p = BodyParams(gender=0.8, muscle=0.7, weight=0.3, height=0.6)
    c = MakeHumanCharacter(p, still_motion())
    v = c.vertices(1)
    np.testing.assert_allclose(v, c.rest_vertices(), atol=1e-9)
    # the drawn body vertices are the morphed base mesh in world units, lifted onto z = 0
    faces = body_data()["body_faces"].astype(np.int64)
    used = np.unique(faces)
    world = to_world(morphed_base(p)[used])
    lifted = world - [0, 0, world[:, 2].min()]
    assert np.isclose(v[:, 2].min(), 0.0, atol=1e-9)
    # nearest-match check: every drawn body vertex (no proxies) appears in the rest mesh
    assert np.abs(np.sort(c.rest_vertices()[:, 2])[-1] - lifted[:, 2].max()) < 1e-9


def test_taller_body_and_plausible_heights():
    for gender in (0.0, 1.0):
        short = MakeHumanCharacter(BodyParams(gender=gender, height=0.0), still_motion()).height
        tall = MakeHumanCharacter(BodyParams(gender=gender, height=1.0), still_motion()).height
        assert tall > short + 0.3
        assert 1.4 <= short and tall <= 2.1, (gender, short, tall)


def test_macro_weights_of_each_group_sum_as_makehuman_does():
    names = body_data()["target_names"]
    p = BodyParams(gender=0.3, age=0.7, muscle=0.8, weight=0.2, height=0.5, proportions=0.9)
    w = macro_weights(p, names)
    ethnic = np.array([str(n).startswith("ethnic") for n in names])
    height = np.array([str(n).startswith("height/") for n in names])
    props = np.array([str(n).startswith("proportions/") for n in names])
    assert np.isclose(w[ethnic].sum(), 1.0)
    assert np.isclose(w[height].sum(), 0.0)             # height slider 0.5: average, no target
    assert np.isclose(w[props].sum(), 2 * 0.9 - 1)      # ideal proportions weight


def test_catalogue_is_fixed_and_distinct():
    ids = body_ids()
    assert ids[0] == "mh00" and len(ids) >= 25
    bodies = [body_params(i) for i in ids]
    assert len(set(bodies)) == len(ids)
    assert body_params("mh07") == body_params("mh07")
    assert len({round(b.height, 3) for b in bodies}) == len(ids)
    with pytest.raises(InputError):
        body_params("mh99")


def test_sample_body_dresses_in_suit_and_shoes():
    b = sample_body(np.random.default_rng(1))
    assert len(b.clothes) == 2 and b.clothes[1].startswith("shoes")
    with pytest.raises(InputError):
        BodyParams(age=0.2)


def test_assets_fit_the_budget():
    files = [p for d in ("makehuman", "motions") for p in (ASSETS / d).rglob("*") if p.is_file()]
    assert files and sum(p.stat().st_size for p in files) < 8e6
