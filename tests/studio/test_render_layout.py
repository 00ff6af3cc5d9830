"""Receiver layout: the default puts the shadow across floor, bunny and a wall; scene.json overrides."""

import json

import numpy as np
import pytest

from calib.errors import InputError
from studio.render.layout import bunny_mesh, default_layout, load_layout, receivers
from studio.render.lights import LightSpec, load_lights


def test_default_layout_follows_the_shadow():
    g, h, L, C = np.zeros(3), 1.75, np.array([-1.5, -1.2, 3.5]), np.array([1.2, -5.0, 1.7])
    lay = default_layout(g, h, L, C)
    d = -L[:2] / np.linalg.norm(L[:2])
    tip = h * np.linalg.norm(L[:2]) / (L[2] - h)  # the head's shadow on the floor
    b = np.asarray(lay.bunny.position)
    assert 0 < b @ d < tip  # the bunny sits in the shadow's path
    wall = np.asarray(lay.walls[0].start), np.asarray(lay.walls[0].end)
    dist = [w @ d for w in wall]
    assert dist[0] == pytest.approx(dist[1]) and 0 < dist[0] < tip  # the shadow climbs the wall
    assert np.allclose(lay.walls[0].end, lay.walls[1].start)  # a corner
    assert (C[:2] @ d) < dist[0]  # the camera is inside the room


def test_receivers_and_bunny_asset():
    v, f = bunny_mesh()
    assert v[:, 2].min() == pytest.approx(0) and 1000 < len(f) < 20000
    recv = receivers(default_layout(np.zeros(3), 1.75, [-1.5, -1.2, 3.5], [1.2, -5, 1.7]))
    assert [r.name for r in recv] == ["floor", "bunny", "wall0", "wall1"]
    bunny = recv[1]
    assert bunny.vertices[:, 2].max() == pytest.approx(0.35)


def test_scene_json_overrides(tmp_path):
    base = default_layout(np.zeros(3), 1.75, [-1.5, -1.2, 3.5], [1.2, -5, 1.7])
    p = tmp_path / "scene.json"
    p.write_text(json.dumps({"walls": [], "bunny": {"position": [1, 2], "height": 0.5}}))
    lay = load_layout(p, base)
    assert lay.walls == () and lay.bunny.position == (1.0, 2.0) and lay.bunny.height == 0.5
    assert lay.floor_size == base.floor_size
    p.write_text(json.dumps({"bunny": {"position": [1]}}))
    with pytest.raises(InputError, match="scene.json: bunny.position"):
        load_layout(p, base)
    p.write_text("{nope")
    with pytest.raises(InputError, match="not valid JSON"):
        load_layout(p, base)
    assert load_layout.__module__ and base.to_json()["bunny"]["height"] == 0.35


def test_lights_json(tmp_path):
    p = tmp_path / "lights.json"
    p.write_text(json.dumps({"lights": [{"name": "a", "position": [0, 0, 3], "radius": 0.2},
                                        {"name": "b", "position": [1, 0, 3], "kind": "area", "radius": 0.5}]}))
    a, b = load_lights(p)
    assert a.radius == 0.2 and b.kind == "area"
    assert b.watts([0, 0, 0]) < LightSpec((1, 0, 3)).watts([0, 0, 0])
    p.write_text(json.dumps({"lights": [{"name": "a", "position": [0, 0]}]}))
    with pytest.raises(InputError, match="lights.json"):
        load_lights(p)
