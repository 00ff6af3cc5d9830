"""Frames in forked workers: the same results as in one process, errors come back, skips pass through."""

import json

import numpy as np
import pytest

from calib.errors import InputError
from studio.pipeline.hull_stage import HullConfig, run_hull_stage
from studio.pipeline.parallel import cpu_workers, map_frames
from studio.pipeline.scene import SceneRequest, build_scene
from tests.recon.shapes import capsule_person, ring_cameras
from tests.studio.sequence_helpers import write_mask_sequence


def test_map_frames_runs_an_unpicklable_function_in_workers():
    offset = np.arange(3)
    square = lambda i, k: int(i * i + k + offset.sum())  # noqa: E731 (a lambda does not pickle: fork carries it)
    got = dict(map_frames(square, range(7), (10,), workers=2))
    assert got == {i: i * i + 13 for i in range(7)}
    assert dict(map_frames(square, range(7), (10,), workers=1)) == got


def _fails(i):
    if i == 3:
        raise ValueError("frame 3 is bad")
    return i


def test_a_workers_error_is_raised_in_the_caller():
    with pytest.raises(ValueError, match="frame 3 is bad"):
        list(map_frames(_fails, range(6), workers=2))


def test_cpu_workers_never_exceeds_the_frames():
    assert cpu_workers(1) == 1 and cpu_workers(5, 3) == 3 and cpu_workers(2, 8) == 2 and cpu_workers(9) >= 1
    with pytest.raises(InputError, match="not a count"):
        cpu_workers(4, -2)


def _sequence(root, n_frames=4, blank=("cam02", 2)):
    cams = ring_cameras(6, jitter=0.4, image_size=(96, 72))
    return write_mask_sequence(root, cams, [capsule_person(g=(0.05 * f, 0.0)) for f in range(n_frames)],
                               blank=[blank])


def _files(out):
    """path -> bytes of every output, subject.json without its timings."""
    got = {}
    for p in sorted(out.rglob("*")):
        if p.is_file():
            got[str(p.relative_to(out))] = p.read_bytes()
    subject = json.loads(got.pop("subject.json"))
    for r in subject["frames"]:
        r.pop("ms")
    return got, subject


def test_workers_write_the_same_files_as_one_process(tmp_path):
    scene = build_scene(SceneRequest(seq_dir=_sequence(tmp_path / "seq")))
    runs = {}
    for workers in (1, 2):
        out = tmp_path / f"out{workers}"
        result = run_hull_stage(scene, HullConfig(resolution=40, texture_size=32), out, workers=workers)
        assert sorted(result.frames) == [0, 1, 3]
        assert result.skipped == [{"frame": 2, "why": "the mask is empty in camera(s) cam02"}]
        runs[workers] = _files(out)
    assert runs[1][0].keys() == runs[2][0].keys() and len(runs[1][0]) == 2 * 3  # a mesh and a shadow per frame
    assert runs[1] == runs[2]
