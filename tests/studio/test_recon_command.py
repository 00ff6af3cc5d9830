"""``studio recon`` end to end on a tiny sequence of a capsule person; and its bad-input message."""

import json

import cv2
import numpy as np
import pytest

from tests.recon.shapes import capsule_person, ring_cameras
from tests.studio.sequence_helpers import write_mask_sequence
from studio.cli import main


def make_seq(root, floor=True, n_frames=2, blank=None):
    cams = ring_cameras(6, jitter=0.4, image_size=(160, 120))
    meshes = [capsule_person(g=(0.05 * f, 0.0)) for f in range(n_frames)]
    return write_mask_sequence(root, cams, meshes, floor, [blank] if blank else ())


def test_recon_writes_meshes_subject_and_shadows(tmp_path):
    seq = make_seq(tmp_path / "seq")
    out = tmp_path / "out"
    assert main(["recon", str(seq), "--out", str(out), "--resolution", "48", "--lights", "3", "1", "2.5"]) == 0
    subject = json.loads((out / "subject.json").read_text())
    assert [r["frame"] for r in subject["frames"]] == [0, 1]
    assert subject["floor_estimated"] is False
    r0 = subject["frames"][0]
    assert r0["h"] == pytest.approx(1.75, rel=0.04)
    assert abs(r0["g"][0]) < 0.06 and abs(r0["g"][1]) < 0.06
    assert (out / "meshes" / "000001.ply").is_file()
    shadow = cv2.imread(str(out / "shadows" / "key" / "000000.png"), cv2.IMREAD_GRAYSCALE)
    assert shadow.shape == (128, 128) and set(np.unique(shadow)) == {0, 255}


def test_recon_estimates_a_missing_floor(tmp_path, capsys):
    seq = make_seq(tmp_path / "seq", floor=False, n_frames=1)
    out = tmp_path / "out"
    assert main(["recon", str(seq), "--out", str(out), "--resolution", "48"]) == 0
    subject = json.loads((out / "subject.json").read_text())
    assert subject["floor_estimated"] is True
    assert np.allclose(subject["floor"]["normal"], [0, 0, 1], atol=0.02)
    assert abs(subject["floor"]["offset"]) < 0.08
    assert "floor estimated" in capsys.readouterr().err


def test_recon_skips_a_frame_with_an_empty_mask(tmp_path, capsys):
    seq = make_seq(tmp_path / "seq", n_frames=2, blank=("cam04", 0))
    out = tmp_path / "out"
    assert main(["recon", str(seq), "--out", str(out), "--resolution", "32"]) == 0
    subject = json.loads((out / "subject.json").read_text())
    assert [r["frame"] for r in subject["frames"]] == [1]
    assert [s["frame"] for s in subject["skipped"]] == [0] and "cam04" in subject["skipped"][0]["why"]
    assert not (out / "meshes" / "000000.ply").exists() and (out / "meshes" / "000001.ply").is_file()
    err = capsys.readouterr().err
    assert "frame 0" in err and "cam04" in err and "skipped" in err


def test_recon_with_no_usable_frame_says_why_on_one_line(tmp_path, capsys):
    seq = make_seq(tmp_path / "seq", n_frames=1, blank=("cam04", 0))
    assert main(["recon", str(seq), "--out", str(tmp_path / "out"), "--resolution", "32"]) == 1
    err = capsys.readouterr().err
    assert "cam04" in err and "empty" in err and "Traceback" not in err
