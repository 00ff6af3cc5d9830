"""Fuzzing calib.json's loader: any text gives a :class:`calib.io.Rig` or one line of CalibError."""

import json

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from calib.camera import Camera
from calib.io import Rig, load_calib, rig_to_dict, save_calib
from calib.plane import Plane
from tests.fuzzing import FUZZ, JSON, load_or_one_line, mutated

GOOD = rig_to_dict(Rig({n: Camera.look_at(c, [0, 0, 1], name=n, dist=[0.01, 0, 0, 0, 0])
                        for n, c in (("cam00", [3.0, 0.0, 1.5]), ("cam01", [0.0, 3.0, 2.0]))},
                       Plane.floor(), units="cm"))


def _check(path):
    rig = load_or_one_line(load_calib, path, names=path)
    if rig is None:
        return
    assert isinstance(rig, Rig) and len(rig) >= 1 and np.all(np.isfinite(rig.up))
    for cam in rig.cameras.values():
        assert all(np.all(np.isfinite(a)) for a in (cam.K, cam.R, cam.t, cam.dist))
    save_calib(rig, path, force=True)  # a loaded rig saves and loads back the same
    assert rig_to_dict(load_calib(path)) == rig_to_dict(rig)


@FUZZ
@given(doc=mutated(GOOD))
def test_mutated_calib_loads_or_says_why_on_one_line(tmp_path, doc):
    path = tmp_path / "calib.json"
    path.write_text(json.dumps(doc))
    _check(path)


@FUZZ
@given(doc=JSON)
def test_any_json_loads_or_says_why_on_one_line(tmp_path, doc):
    path = tmp_path / "calib.json"
    path.write_text(json.dumps(doc))
    _check(path)


@FUZZ
@given(data=st.binary(max_size=64) | st.text(max_size=64).map(str.encode),
       cut=st.integers(0, len(json.dumps(GOOD))))
def test_truncated_or_garbled_files_say_why_on_one_line(tmp_path, data, cut):
    path = tmp_path / "calib.json"
    path.write_bytes(json.dumps(GOOD).encode()[:cut] + data)
    _check(path)


def test_deeply_nested_json_is_one_line(tmp_path):
    path = tmp_path / "calib.json"
    path.write_text("[" * 100_000 + "]" * 100_000)
    assert load_or_one_line(load_calib, path, names=path) is None


def test_deeply_nested_json_files_are_one_line_for_every_reader(tmp_path):
    from calib.fileio import read_json
    from studio.sequence.metadata import read_json as read_object

    path = tmp_path / "lights.json"
    path.write_text("[" * 100_000 + "]" * 100_000)
    for read in (read_json, read_object):
        assert load_or_one_line(read, path, names=path) is None
