"""studio adapt on a tiny take: the hull's shadows as targets, whole frames held out, the best checkpoint written."""

import pytest

from calib.errors import InputError
from studio.commands.adapt import parse_frames


def test_parse_frames():
    assert parse_frames("0:48") == (0, 48)
    assert parse_frames(":10") == (0, 10)
    assert parse_frames("5:") == (5, None)
    for bad in ("5", "a:b", "9:3", "-1:4"):
        with pytest.raises(InputError, match="--frames"):
            parse_frames(bad)


@pytest.fixture(scope="module")
def take(tmp_path_factory):
    from studio.synth.characters import make_character
    from studio.synth.ring import RingSpec
    from studio.synth.sequence import SequenceSpec, write_sequence

    seq = tmp_path_factory.mktemp("take") / "seq"
    write_sequence(seq, make_character("CesiumMan"),
                   SequenceSpec(frames=5, ring=RingSpec(n=3, image_size=(96, 72)), rgb_cameras=()))
    return seq


def test_adapt_writes_a_checkpoint_that_process_can_use(take, tiny_synthetic, tmp_path, capsys):
    import json

    from studio.canonical.checkpoint import read_checkpoint
    from studio.canonical.data import load_split
    from studio.canonical.predict import ShadowPredictor
    from studio.cli import main

    _, ckpt = tiny_synthetic
    out = tmp_path / "adapted.pt"
    args = ["adapt", str(take), "--out", str(out), "--checkpoint", str(ckpt), "--minutes", "0.1",
            "--resolution", "32", "--lights", "2", "--workers", "1", "--frames", "0:5"]
    assert main(args) in (0, None)
    err = capsys.readouterr().err
    assert "before training" in err and "val IoU" in err
    blob = read_checkpoint(out)
    assert blob["meta"]["init"]["checkpoint"] == str(ckpt)
    assert "val_iou" in blob["meta"]["history"][-1]
    ShadowPredictor(out)  # loads like any checkpoint
    data = out.with_name("adapted.data")
    split = load_split(data, "train", keys=("theta", "frame"))
    assert sorted(set(split.arrays["frame"].astype(int))) == [0, 1, 2, 3, 4]
    assert len(set(split.arrays["shard"])) == 5  # one shard per frame: validation holds out whole frames
    assert json.loads((data / "dataset.json").read_text())["config"]["source"] == "studio adapt"
    assert main(args) != 0 and "already exists" in capsys.readouterr().err


def test_adapt_refuses_a_take_too_short(take, tiny_synthetic, tmp_path, capsys):
    from studio.cli import main

    _, ckpt = tiny_synthetic
    rc = main(["adapt", str(take), "--out", str(tmp_path / "a.pt"), "--checkpoint", str(ckpt), "--frames", "0:2"])
    assert rc != 0 and "at least 4" in capsys.readouterr().err
