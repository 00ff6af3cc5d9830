"""``studio synth sequence --height``, and the warning for a glTF character whose units make an
implausible person (a unit error): a tiny hand-written .gltf box 0.16 units tall."""

import base64
import json
from pathlib import Path

import numpy as np
import pytest

from studio.cli import main

pytest.importorskip("bpy")

TINY = ["--cameras", "2", "--frames", "2", "--size", "64x48", "--rgb-cameras", "none"]


def write_box_gltf(path: Path, height: float) -> Path:
    """A .gltf (buffers inline) of one box ``height`` units tall standing on the floor, with a
    2-key animation that slides it sideways (the importer needs one)."""
    x, y = 0.15 * height, 0.075 * height
    v = np.array([[sx * x, sy * y, z] for z in (0.0, height) for sy in (-1, 1) for sx in (-1, 1)], np.float32)
    v = v[:, [0, 2, 1]] * np.float32([1, 1, -1])  # Z up -> glTF's Y up
    f = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]], np.uint16)
    blobs = [v.tobytes(), f.tobytes(), np.float32([0, 1]).tobytes(), np.float32([[0, 0, 0], [x, 0, 0]]).tobytes()]
    starts = np.cumsum([0] + [len(b) for b in blobs])
    data = b"".join(blobs)
    views = [{"buffer": 0, "byteOffset": int(o), "byteLength": len(b)} for o, b in zip(starts, blobs)]
    accessors = [{"bufferView": 0, "componentType": 5126, "count": 8, "type": "VEC3",
                  "min": v.min(0).tolist(), "max": v.max(0).tolist()},
                 {"bufferView": 1, "componentType": 5123, "count": 36, "type": "SCALAR"},
                 {"bufferView": 2, "componentType": 5126, "count": 2, "type": "SCALAR", "min": [0.0], "max": [1.0]},
                 {"bufferView": 3, "componentType": 5126, "count": 2, "type": "VEC3"}]
    path.write_text(json.dumps({
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0, "name": "box"}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "buffers": [{"byteLength": len(data), "uri": "data:application/octet-stream;base64,"
                     + base64.b64encode(data).decode()}],
        "bufferViews": views, "accessors": accessors,
        "animations": [{"name": "slide", "samplers": [{"input": 2, "output": 3}],
                        "channels": [{"sampler": 0, "target": {"node": 0, "path": "translation"}}]}]}))
    return path


def test_a_16_cm_character_is_warned_about_and_height_scales_it(tmp_path, capsys):
    box = write_box_gltf(tmp_path / "box.gltf", 0.16)
    assert main(["synth", "sequence", str(tmp_path / "small"), "--character", str(box), *TINY]) == 0
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if "outside the plausible" in line]
    assert len(lines) == 1 and "character box" in lines[0] and "0.16 m tall" in lines[0]
    assert "--height 1.7" in lines[0]
    assert main(["synth", "sequence", str(tmp_path / "tall"), "--character", str(box), "--height", "1.7",
                 "--camera-height", "1.5", "2.5", *TINY]) == 0
    assert "outside the plausible" not in capsys.readouterr().err
    subject = json.loads((tmp_path / "tall" / "truth" / "subject.json").read_text())
    assert [f["h"] for f in subject["frames"]] == pytest.approx([1.7, 1.7], abs=1e-3)


def test_height_is_refused_for_makehuman_bodies(tmp_path, capsys):
    assert main(["synth", "sequence", str(tmp_path / "mh"), "--character", "makehuman:mh00", "--height", "1.7",
                 *TINY]) == 1
    err = capsys.readouterr().err.strip()
    assert "--height" in err and "\n" not in err
