import json

import numpy as np
import pytest

from calib.camera import Camera
from calib.errors import CalibError, InputError
from calib.io import Rig, load_calib, save_calib
from calib.plane import Plane


def _rig():
    a = Camera.look_at([3.0, -2.0, 1.6], [0, 0, 1], dist=[0.01, -0.002, 0.0003, 0.0001, 0.0], name="A")
    b = Camera.look_at([-2.5, 2.0, 2.2], [0, 0, 0.8], fov_deg=63.1234567, image_size=(1920, 1080), name="B")
    return Rig({"A": a, "B": b}, floor=Plane([0.01, 0.0, 1.0], 0.02))


def test_save_then_load_is_exact(tmp_path):
    rig = _rig()
    save_calib(rig, tmp_path / "calib.json")
    back = load_calib(tmp_path / "calib.json")
    assert back.names == rig.names
    for name in rig.names:
        for key in ("K", "R", "t", "dist"):
            assert np.array_equal(getattr(back[name], key), getattr(rig[name], key)), key
        assert back[name].image_size == rig[name].image_size
    assert np.array_equal(back.floor.normal, rig.floor.normal) and back.floor.offset == rig.floor.offset


def test_save_refuses_to_overwrite(tmp_path):
    save_calib(_rig(), tmp_path / "calib.json")
    with pytest.raises(InputError, match="already exists"):
        save_calib(_rig(), tmp_path / "calib.json")
    save_calib(_rig(), tmp_path / "calib.json", force=True)


def test_floor_missing_means_unknown(tmp_path):
    rig = _rig()
    save_calib(Rig(rig.cameras), tmp_path / "calib.json")
    assert load_calib(tmp_path / "calib.json").floor is None


def _write_bad(tmp_path, edit):
    save_calib(_rig(), tmp_path / "calib.json")
    d = json.loads((tmp_path / "calib.json").read_text())
    edit(d["cameras"]["B"])
    (tmp_path / "calib.json").write_text(json.dumps(d))
    return tmp_path / "calib.json"


def _assert_one_line(err, path, *words):
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(str(path)), msg
    for w in words:
        assert w in msg, (w, msg)


def test_non_orthonormal_R(tmp_path):
    path = _write_bad(tmp_path, lambda c: c["R"][0].__setitem__(0, c["R"][0][0] * 1.01))
    with pytest.raises(CalibError, match="not orthonormal") as e:
        load_calib(path)
    _assert_one_line(e, path, "'B'", "R")


def test_reflection_R(tmp_path):
    path = _write_bad(tmp_path, lambda c: c.__setitem__("R", (-np.array(c["R"])).tolist()))
    with pytest.raises(CalibError, match="det -1") as e:
        load_calib(path)
    _assert_one_line(e, path, "'B'", "R")


@pytest.mark.parametrize("value", [0.0, -800.0])
def test_non_positive_focal_length(tmp_path, value):
    path = _write_bad(tmp_path, lambda c: c["K"][1].__setitem__(1, value))
    with pytest.raises(CalibError, match="non-positive focal length") as e:
        load_calib(path)
    _assert_one_line(e, path, "'B'", "K")


@pytest.mark.parametrize("key", ["K", "R", "t", "image_size"])
def test_missing_key(tmp_path, key):
    path = _write_bad(tmp_path, lambda c: c.pop(key))
    with pytest.raises(CalibError, match=f"missing the key '{key}'") as e:
        load_calib(path)
    _assert_one_line(e, path, "'B'")


def test_nan(tmp_path):
    save_calib(_rig(), tmp_path / "calib.json")
    text = (tmp_path / "calib.json").read_text()
    d = json.loads(text)
    d["cameras"]["B"]["t"][1] = float("nan")  # json.dumps writes NaN, as numpy-minded tools do
    (tmp_path / "calib.json").write_text(json.dumps(d))
    with pytest.raises(CalibError, match="NaN") as e:
        load_calib(tmp_path / "calib.json")
    _assert_one_line(e, tmp_path / "calib.json", "'B'", "'t'")


def test_bad_json(tmp_path):
    path = tmp_path / "calib.json"
    path.write_text('{"cameras": {"A": {"K": [[1, 0, 0], ')
    with pytest.raises(CalibError, match="not valid JSON") as e:
        load_calib(path)
    _assert_one_line(e, path, "line 1")


@pytest.mark.parametrize("edit, words", [
    (lambda c: c.__setitem__("K", [[1, 2], [3]]), ["'B'", "'K'"]),
    (lambda c: c.__setitem__("t", "forward"), ["'B'", "'t'"]),
    (lambda c: c.__setitem__("image_size", [640.5, 480]), ["'B'", "'image_size'"]),
    (lambda c: c.__setitem__("dist", [0.1, 0.2, 0.3]), ["'B'", "dist"]),
])
def test_malformed_fields_name_the_field(tmp_path, edit, words):
    path = _write_bad(tmp_path, edit)
    with pytest.raises(CalibError) as e:
        load_calib(path)
    _assert_one_line(e, path, *words)


def test_missing_file(tmp_path):
    with pytest.raises(CalibError, match="no such calibration file"):
        load_calib(tmp_path / "nope.json")


@pytest.mark.parametrize("edit, words", [
    (lambda d: d["cameras"]["B"]["K"][0].__setitem__(0, "188"), ["'B'", "'K'", "the string '188'", "quotes"]),
    (lambda d: d["cameras"]["B"].__setitem__("image_size", ["1920", 1080]), ["'image_size'", "'1920'"]),
    (lambda d: d["cameras"]["B"]["t"].__setitem__(2, True), ["'t'", "true"]),
    (lambda d: d["floor"].__setitem__("offset", "0.02"), ["floor offset", "'0.02'"]),
    (lambda d: d["floor"].__setitem__("offset", None), ["floor offset", "null"]),
    (lambda d: d.__setitem__("world_up", [0, 0, 0]), ["world_up", "not all zero"]),
    (lambda d: d.__setitem__("world_up", [0, 1]), ["world_up", "three"]),
])
def test_numbers_given_as_strings_and_odd_values_are_refused(tmp_path, edit, words):
    save_calib(_rig(), tmp_path / "calib.json")
    d = json.loads((tmp_path / "calib.json").read_text())
    edit(d)
    (tmp_path / "calib.json").write_text(json.dumps(d))
    with pytest.raises(CalibError) as e:
        load_calib(tmp_path / "calib.json")
    _assert_one_line(e, tmp_path / "calib.json", *words)


def test_rotation_rounded_to_3_decimals_is_refused_with_the_tolerance(tmp_path):
    path = _write_bad(tmp_path, lambda c: c.__setitem__("R", np.round(c["R"], 3).tolist()))
    with pytest.raises(CalibError, match="not orthonormal") as e:
        load_calib(path)
    _assert_one_line(e, path, "'B'", "tolerance 1e-05", "6 decimals")
    path = _write_bad(tmp_path / "six", lambda c: c.__setitem__("R", np.round(c["R"], 6).tolist()))
    assert load_calib(path)["B"].R.shape == (3, 3)  # six decimals meet the tolerance
