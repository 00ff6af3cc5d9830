import json

import numpy as np
import pytest

from calib.camera import Camera
from calib.errors import InputError
from studio.pipeline.lights import DEFAULT_ANGLE, DEFAULT_HEIGHT, default_light, parse_lights


def test_default_light_is_beside_the_camera():
    cam = Camera.look_at([4.0, 0.0, 2.0], [0, 0, 1])
    L = default_light(np.zeros(3), cam)
    assert L[2] == pytest.approx(DEFAULT_HEIGHT)
    azimuth = np.degrees(np.arctan2(L[1], L[0]))
    assert abs(abs(azimuth) - DEFAULT_ANGLE) < 1e-6


def test_lights_from_triples_and_from_a_file_have_the_same_type(tmp_path):
    one = parse_lights(["1", "2", "3"])
    assert [s.name for s in one] == ["key"] and one[0].position == (1.0, 2.0, 3.0)
    two = parse_lights(["1", "2", "3", "4", "5", "6"], radius=0.1)
    assert [s.name for s in two] == ["light00", "light01"] and two[1].radius == 0.1
    path = tmp_path / "lights.json"
    path.write_text(json.dumps({"lights": [{"name": "rim", "position": [0, 1, 2], "radius": 0.2}]}))
    from_file = parse_lights([str(path)])
    assert type(from_file[0]) is type(one[0]) and from_file[0].name == "rim"
    assert parse_lights(None) is None


def test_bad_lights_say_what_is_wrong():
    with pytest.raises(InputError, match="triples"):
        parse_lights(["1", "2"])
    with pytest.raises(InputError, match="x y z numbers or one lights.json"):
        parse_lights(["1", "two", "3"])
    with pytest.raises(InputError, match="finite"):
        parse_lights(["1", "nan", "3"])
    with pytest.raises(InputError, match="no-such.json"):
        parse_lights(["no-such.json"])
