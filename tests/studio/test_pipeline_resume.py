"""Resumable runs: a rerun reuses the frames whose inputs did not change (studio.pipeline.resume)."""

import json
import shutil

import cv2
import numpy as np
import pytest

from studio.bench.compare_runs import differences
from studio.bench.runs import redone
from studio.cli import main
from studio.pipeline.resume import Digest, FrameCache, code_digest
from tests.studio.conftest import tiny_process_args


def _redone(err: str) -> dict[str, int]:
    """stage -> frames redone, from the console line of a resumed run (studio.bench.runs.redone)."""
    got = redone(err)
    assert got is not None, " ".join(err.split())[-2000:]
    return got


def _copy(run, tmp_path):
    seq, ckpt, out = run
    shutil.copytree(out, tmp_path / "out")
    return seq, ckpt, tmp_path / "out"


def _snapshot(folder):
    return {p: (p.stat().st_mtime_ns, p.read_bytes()) for p in folder.rglob("*") if p.is_file()}


def test_a_rerun_with_nothing_changed_redoes_nothing_and_rewrites_nothing(tiny_run, tmp_path, capsys):
    seq, ckpt, out = _copy(tiny_run, tmp_path)
    before = _snapshot(out)
    capsys.readouterr()
    assert main(tiny_process_args(seq, ckpt, out, "--workers", "2")) == 0  # how it runs is not what it gives
    err = " ".join(capsys.readouterr().err.split())
    assert "nothing changed since the run of" in err and "reused 3 of 3 frames" in err
    assert _snapshot(out) == before


def test_a_rerun_rebuilds_what_is_missing_from_the_per_frame_records(tiny_run, tmp_path, capsys):
    seq, ckpt, out = _copy(tiny_run, tmp_path)
    (out / "report.html").unlink()
    (out / "video" / "side_by_side.mp4").unlink()
    capsys.readouterr()
    assert main(tiny_process_args(seq, ckpt, out)) == 0
    err = " ".join(capsys.readouterr().err.split())
    assert "frames reused from the earlier run: recon 3 of 3, cnn 3 of 3, render 3 of 3" in err
    assert _redone(err) == {"recon": 0, "cnn": 0, "render": 0}
    assert differences(tiny_run[2], out) == []
    assert (out / "video" / "side_by_side.mp4").read_bytes() == (tiny_run[2] / "video" / "side_by_side.mp4").read_bytes()


def test_a_changed_mask_redoes_that_frame_only(tiny_run, tmp_path, capsys):
    seq0, ckpt, out = _copy(tiny_run, tmp_path)
    seq = tmp_path / "seq"
    shutil.copytree(seq0, seq)
    path = seq / "cam01" / "masks" / "000001.png"
    mask = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    ys, xs = np.nonzero(mask)
    mask[ys.min():ys.min() + 3] = 0  # shave the top of the head in a hull camera (not the monocular one)
    cv2.imwrite(str(path), mask)
    capsys.readouterr()
    assert main(tiny_process_args(seq, ckpt, out)) == 0
    assert _redone(capsys.readouterr().err) == {"recon": 1, "cnn": 0, "render": 1}
    changed = differences(tiny_run[2], out)
    assert "recon/meshes/000001.ply" in changed and "recon/meshes/000000.ply" not in changed
    assert not any(p.startswith("cnn/") for p in changed)


def test_an_interrupted_run_goes_on_where_it_stopped(tiny_run, tmp_path, monkeypatch, capsys):
    from studio.pipeline import render_stage

    seq, ckpt, _ = tiny_run
    out = tmp_path / "out"
    real = render_stage._render_task

    def stop_at_frame_1(f, *a, **k):
        if f == 1:
            raise KeyboardInterrupt
        return real(f, *a, **k)

    monkeypatch.setattr(render_stage, "_render_task", stop_at_frame_1)
    assert main(tiny_process_args(seq, ckpt, out)) == 130
    assert "run the same command again to continue it" in " ".join(capsys.readouterr().err.split())
    monkeypatch.undo()
    assert main(tiny_process_args(seq, ckpt, out)) == 0
    assert _redone(capsys.readouterr().err) == {"recon": 0, "cnn": 0, "render": 2}  # frame 0 was rendered
    assert differences(tiny_run[2], out) == []


def test_fewer_frames_or_another_light_leave_no_stale_file(tiny_run, tmp_path, capsys):
    seq, ckpt, out = _copy(tiny_run, tmp_path)
    assert main(tiny_process_args(seq, ckpt, out, "--frames", "0", "1", "--lights", "1.5", "-2.5", "2.6",
                                  "--no-render")) == 0
    files = {str(p.relative_to(out)) for p in out.rglob("*") if p.is_file()}
    assert not any("000002" in f for f in files)  # frame 2 is no longer part of the run
    assert not any(f.startswith(("render/", "cache/render/", "video/side_by_side")) for f in files)  # nor renders
    assert _redone(capsys.readouterr().err) == {"recon": 2, "cnn": 2}  # another light: other shadows
    scene = json.loads((out / "scene.json").read_text())
    assert scene["frames"] == [0, 1] and scene["lights"][0]["position_user"] == [1.5, -2.5, 2.6]


def test_force_redoes_everything(tiny_run, tmp_path, capsys):
    seq, ckpt, out = _copy(tiny_run, tmp_path)
    assert main(tiny_process_args(seq, ckpt, out, "--no-render", "--no-report", "--force")) == 0
    assert "reused" not in capsys.readouterr().err
    assert not (out / "render").exists() and not (out / "report.html").exists()


def test_digest_covers_values_not_identities():
    a = Digest().add(np.zeros((2, 3)), {"b": 1, "a": [1.0, None]}, "x").hex()
    assert a == Digest().add(np.zeros((2, 3)), {"a": [1.0, None], "b": 1}, "x").hex()
    assert a != Digest().add(np.zeros((3, 2)), {"a": [1.0, None], "b": 1}, "x").hex()  # the shape counts
    assert a != Digest().add(np.zeros((2, 3), np.float32), {"a": [1.0, None], "b": 1}, "x").hex()
    with pytest.raises(TypeError):
        Digest().add(object())
    assert code_digest("recon") != code_digest("temporal") and len(code_digest("calib", "recon")) == 64


def test_frame_cache_reuses_only_a_matching_complete_record(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "000003.png").write_bytes(b"x")
    cache = FrameCache(tmp_path, "stage")
    cache.put(3, "d1", {"value": 1}, ["a/000003.png"])
    again = FrameCache(tmp_path, "stage")
    assert again.get(3, "d2") is None and again.get(3, "d1") == {"value": 1} and again.reused == 1
    (tmp_path / "a" / "000003.png").unlink()
    assert FrameCache(tmp_path, "stage").get(3, "d1") is None  # its output file is gone
    assert FrameCache(tmp_path, "stage", reuse=False).get(3, "d1") is None
    (tmp_path / "a" / "000003.png").write_bytes(b"x")
    assert FrameCache(tmp_path, "stage").prune([0, 1]) == 1
    assert not (tmp_path / "a" / "000003.png").exists() and not list((tmp_path / "cache" / "stage").iterdir())


def test_the_cnn_digest_changes_with_the_weights_and_the_flip_averaging(tiny_synthetic):
    from studio.canonical.predict import ShadowPredictor
    from studio.pipeline.cnn_stage import frame_digest
    from studio.pipeline.scene import SceneRequest, build_scene

    seq, ckpt = tiny_synthetic
    scene = build_scene(SceneRequest(seq_dir=seq))
    plain, flipped = ShadowPredictor(ckpt), ShadowPredictor(ckpt, flip=True)
    assert frame_digest(scene, plain, 0) == frame_digest(scene, ShadowPredictor(ckpt), 0)
    assert frame_digest(scene, plain, 0) != frame_digest(scene, flipped, 0)
    assert frame_digest(scene, plain, 0) != frame_digest(scene, plain, 1)  # another mask
