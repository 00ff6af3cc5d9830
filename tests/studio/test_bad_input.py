"""The bad-input table of ``studio process``: implausible inputs that load (units, lights, masks,
calib.json's numbers) and warnings that repeat per camera or frame.

Each row runs the CLI on a 4-camera, 2-frame, 64x48 sequence of a capsule person, over an earlier
complete output (``--force``), and checks: the exit status; that the message is one line with its
key words; for an error, that the earlier output is untouched; for a warning, that every output
file is valid and that the warning is said once. The rows for file-system faults and interrupts
are in tests/studio/test_faults.py.
"""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest

from recon.mesh import read_ply
from studio.cli import main
from tests.recon.shapes import capsule_person, ring_cameras
from tests.studio.sequence_helpers import write_mask_sequence

SIZE = (64, 48)


def capsule_sequence(root: Path, cams) -> Path:
    """calib.json (floor z = 0) and 2 frames of masks of a capsule person for ``cams``."""
    return write_mask_sequence(root, cams, [capsule_person(g=(0.05 * f, 0.0)) for f in range(2)])


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    """(sequence, tiny checkpoint, earlier complete output) shared by the rows (each copies them)."""
    from studio.canonical.checkpoint import save_checkpoint
    from studio.canonical.model import ModelConfig, build_model

    root = tmp_path_factory.mktemp("bad_input")
    seq = capsule_sequence(root / "seq", ring_cameras(4, jitter=0.4, image_size=SIZE))
    cfg = ModelConfig(n=32, n_down=2, latent_kernel=3, base_channels=4, latent_channels=8)
    ckpt = save_checkpoint(root / "m.pt", build_model(cfg), cfg, meta={"pad": 1.3})
    assert main(_args(seq, root / "earlier", ckpt)) == 0
    return seq, ckpt, root / "earlier"


def _args(seq, out, ckpt, *extra) -> list[str]:
    return ["process", str(seq), "--out", str(out), "--force", "--checkpoint", str(ckpt), "--no-render",
            "--no-report", "--temporal", "none", "--resolution", "24", "--workers", "1", *extra]


def _edit_calib(seq: Path, edit) -> None:
    d = json.loads((seq / "calib.json").read_text())
    edit(d)
    (seq / "calib.json").write_text(json.dumps(d))


def _millimetres(seq):
    _edit_calib(seq, lambda d: [c.__setitem__("t", [1000 * x for x in c["t"]]) for c in d["cameras"].values()])


def _fx_as_string(seq):
    _edit_calib(seq, lambda d: d["cameras"]["cam00"]["K"][0].__setitem__(0, str(d["cameras"]["cam00"]["K"][0][0])))


def _rounded_rotation(seq):
    _edit_calib(seq, lambda d: d["cameras"]["cam01"].__setitem__("R", np.round(d["cameras"]["cam01"]["R"], 3).tolist()))


def _mask(camera: str, frame: int, value: int):
    def edit(seq):
        cv2.imwrite(str(seq / camera / "masks" / f"{frame:06d}.png"), np.full(SIZE[::-1], value, np.uint8))
    return edit


def _write(relative: str, data: bytes):
    def edit(seq):
        (seq / relative).write_bytes(data)
    return edit


def _remove(relative: str):
    return lambda seq: (seq / relative).unlink()


def _truncated_calib(seq):
    (seq / "calib.json").write_text((seq / "calib.json").read_text()[:200])


def _nan_in_k(seq):
    _edit_calib(seq, lambda d: d["cameras"]["cam00"]["K"][0].__setitem__(0, float("nan")))


def _reflected_rotation(seq):
    _edit_calib(seq, lambda d: d["cameras"]["cam01"].__setitem__(
        "R", (np.diag([1.0, 1.0, -1.0]) @ np.array(d["cameras"]["cam01"]["R"])).tolist()))


def _small_mask(seq):
    cv2.imwrite(str(seq / "cam02" / "masks" / "000000.png"), np.zeros((10, 12), np.uint8))


def _cameras_that_cut_the_head(seq):
    """8 close cameras with a narrow view: every one sees only part of the hull."""
    shutil.rmtree(seq)
    capsule_sequence(seq, ring_cameras(8, radius=2.2, image_size=SIZE, fov_deg=38.0))


# (id, edit of the sequence, extra arguments, exit status, the message's key words)
ROWS = [
    ("calib in mm, no unit said", _millimetres, ["--frames", "0"], 0,
     ["warning:", "the subject", "outside the plausible 0.3-3 m", "look like mm, not m", "x 0.001",
      '"units": "mm"', "--units mm"]),
    ("light under the floor", None, ["--lights", "2", "1", "-0.5"], 1,
     ["error:", "light 'key' at (2, 1, -0.5)", "0.50 m below the floor"]),
    ("light inside the subject (hip)", None, ["--lights", "0", "0", "0.9"], 1,
     ["error:", "light 'key'", "inside the subject's bounding box", "at least 0.5 m"]),
    ("light nearer than 0.5 m", None, ["--lights", "0.6", "0", "1.0", "--frames", "0"], 0,
     ["warning:", "1 light(s) nearer than 0.5 m", "'key'", "move the light further away"]),
    ("light straight above the subject", None, ["--lights", "0", "0", "4.5", "--frames", "0"], 0,
     ["warning:", "light 'key' almost straight above or below", "move the light to the side"]),
    ("NaN in --lights", None, ["--lights", "nan", "1", "2"], 1, ["error:", "--lights", "'nan'", "finite"]),
    ("infinity in --lights", None, ["--lights", "1", "inf", "2"], 1, ["error:", "--lights", "'inf'", "finite"]),
    ("--resolution -5", None, ["--resolution", "-5"], 1, ["error:", "--resolution", "at least 2", "-5"]),
    ("all-white mask in one camera", _mask("cam02", 0, 255), ["--frames", "0"], 0,
     ["warning:", "1 mask(s) cover more than 90%", "cam02 frame 0, 100%", "--hull-cameras"]),
    ("empty mask in the monocular camera", _mask("cam00", 1, 0), [], 0,
     ["warning:", "1 frame(s) have an empty mask in the monocular camera cam00", "skipped", "000001"]),
    ("fx given as a string", _fx_as_string, [], 1,
     ["error:", "calib.json", "camera 'cam00' field 'K'", "the string", "without quotes"]),
    ("R rounded to 3 decimals", _rounded_rotation, [], 1,
     ["error:", "camera 'cam01'", "not orthonormal", "tolerance 1e-05", "6 decimals"]),
    ("8 cameras that each see part of the hull outside", _cameras_that_cut_the_head, ["--frames", "0"], 0,
     ["warning:", "part of the hull lies outside the image of 8 camera(s)", "worst:", "outside_fraction"]),
    # the cases that worked before issue 13, kept in the table
    ("corrupt mask", _write("cam01/masks/000000.png", b"\x89PNG garbage"), [], 1,
     ["error:", "cam01/masks/000000.png", "corrupt or not a PNG file"]),
    ("missing mask frame", _remove("cam01/masks/000001.png"), [], 1,
     ["error:", "camera 'cam01' is missing frame 000001", "1 of 2 mask frames missing"]),
    ("wrong-size mask", _small_mask, [], 1,
     ["error:", "cam02/masks/000000.png", "frame is 12x10 but camera 'cam02' is 64x48"]),
    ("empty mask in a hull camera", _mask("cam02", 0, 0), [], 0,
     ["warning:", "1 frame(s) skipped, no hull", "the mask is empty in camera(s) cam02"]),
    ("truncated calib.json", _truncated_calib, [], 1, ["error:", "calib.json: not valid JSON", "char 200"]),
    ("NaN in K", _nan_in_k, [], 1, ["error:", "camera 'cam00' field 'K' contains NaN or infinity", "calib.json"]),
    ("reflected R", _reflected_rotation, [], 1, ["error:", "camera 'cam01': R has det -1", "a reflection"]),
    ("unknown camera", None, ["--camera", "cam99"], 1,
     ["error:", "camera 'cam99' is not in the sequence", "it has cam00, cam01, cam02, cam03"]),
    ("bad checkpoint", _write("bad.pt", b"not a checkpoint"), ["--checkpoint", "{seq}/bad.pt"], 1,
     ["error:", "bad.pt: not a readable checkpoint", "UnpicklingError"]),
]


def _digest(folder: Path) -> dict[str, str]:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def _assert_valid(folder: Path) -> None:
    """Every JSON parses, every PNG decodes, every PLY reads; scores.json lists its frames."""
    for p in folder.rglob("*"):
        if p.suffix == ".json":
            json.loads(p.read_text())
        elif p.suffix == ".png":
            assert cv2.imread(str(p), cv2.IMREAD_UNCHANGED) is not None, p
        elif p.suffix == ".ply":
            assert len(read_ply(p).faces) > 0, p
    assert json.loads((folder / "scores.json").read_text())["frames"]


@pytest.mark.parametrize("row", ROWS, ids=[r[0] for r in ROWS])
def test_bad_input_table(base, tmp_path, capsys, row):
    _, edit, extra, rc, words = row
    seq_base, ckpt, earlier = base
    seq, out = tmp_path / "seq", tmp_path / "out"
    shutil.copytree(seq_base, seq)
    shutil.copytree(earlier, out)
    if edit is not None:
        edit(seq)
    before = _digest(out)
    capsys.readouterr()
    assert main(_args(seq, out, ckpt, *(a.format(seq=seq) for a in extra))) == rc
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if words[1] in line]
    assert len(lines) == 1, err  # said once, on one line
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert "Traceback" not in err and "UserWarning" not in err
    if not any("plausible" in w for w in words):  # no false alarm about the height (cameras that cut the subject)
        assert "outside the plausible" not in err, err
    if rc:
        assert err.strip().splitlines()[-1] == lines[0] and _digest(out) == before  # nothing lost
    else:
        _assert_valid(out)


def test_an_existing_folder_that_is_no_earlier_run_is_not_overwritten(base, tmp_path, capsys):
    """An earlier run of studio process is updated in place (tests/studio/test_pipeline_resume.py);
    any other existing folder needs --force."""
    seq, ckpt, earlier = base
    out = tmp_path / "out"
    shutil.copytree(earlier, out)
    (out / "run.json").unlink()  # now just a folder of files
    before = _digest(out)
    capsys.readouterr()
    assert main(_args(seq, out, ckpt, "--no-force")) == 1
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert "already exists (use --force to overwrite)" in line and str(out) in line
    assert _digest(out) == before


def test_frames_skipped_for_an_empty_monocular_mask_are_listed(base, tmp_path):
    seq_base, ckpt, _ = base
    seq = tmp_path / "seq"
    shutil.copytree(seq_base, seq)
    _mask("cam00", 1, 0)(seq)
    assert main(_args(seq, tmp_path / "out", ckpt)) == 0
    for name in ("scores.json", "recon/subject.json"):
        skipped = json.loads((tmp_path / "out" / name).read_text())["skipped"]
        assert [s["frame"] for s in skipped] == [1] and "monocular camera cam00" in skipped[0]["why"], name
    assert [r["frame"] for r in json.loads((tmp_path / "out" / "scores.json").read_text())["frames"]] == [0]
