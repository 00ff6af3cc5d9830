"""truth/ of synthetic sequences: per-frame g, h and the posed mesh."""

import numpy as np
import pytest

from calib.errors import InputError
from studio.sequence import open_sequence
from tests.studio.sequence_helpers import make_sequence


def test_truth_gives_g_h_and_meshes(tmp_path):
    seq = open_sequence(make_sequence(tmp_path, truth=True))
    truth = seq.truth
    assert truth.frames == [0, 1, 2] and truth.character == "box" and truth.motion == "slide"
    np.testing.assert_allclose(truth.g(2), [0.2, 0, 0])
    assert truth.h(1) == 1.7
    assert truth.mesh_path(1) == tmp_path / "truth" / "meshes" / "000001.ply" and truth.has_mesh(1)
    v, f = truth.mesh(1)
    assert v.shape == (8, 3) and f.shape == (12, 3)
    np.testing.assert_allclose(v.min(axis=0), [-0.1, -0.15, 0], atol=1e-6)
    np.testing.assert_allclose(v.max(axis=0), [0.3, 0.15, 1.7], atol=1e-6)


def test_truth_errors_name_the_file(tmp_path):
    truth = open_sequence(make_sequence(tmp_path, truth=True)).truth
    with pytest.raises(InputError, match="subject.json: no entry for frame 9"):
        truth.g(9)
    path = truth.mesh_path(0)
    path.write_text("garbage")
    with pytest.raises(InputError, match=f"{path}: "):
        truth.mesh(0)
    (tmp_path / "truth" / "subject.json").unlink()
    with pytest.raises(InputError, match="subject.json: missing"):
        open_sequence(tmp_path)
