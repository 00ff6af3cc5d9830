"""Faults on a tiny sequence: Ctrl-C and SIGTERM in every stage, a full and a read-only disk, and
``--force`` over an earlier output.

Each interrupt test starts ``studio recon``, ``studio process`` or ``studio render sequence``
as a subprocess on a 3-camera, 4-frame 96x72 sequence of a capsule person, waits until the
stage has started (a line of its output, or, for the imports of bpy and open3d, the library
mapped into the process), sends the signal and checks: the exit status (130 for SIGINT, 143
for SIGTERM), the time to stop (under 2 s), one line saying so and no traceback, and that
every file left is complete, with INCOMPLETE.json marking the run unfinished. The disk-full
and read-only tests mount a small tmpfs in a private mount namespace (``unshare``) and skip
where that is not allowed.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import cv2
import pytest

from recon.mesh import Mesh, read_ply, write_ply
from studio.pipeline.run_folder import MARKER
from tests.recon.shapes import capsule_person, ring_cameras
from tests.studio.sequence_helpers import write_mask_sequence

STOP_S = 2.0
pytestmark = pytest.mark.skipif(sys.platform != "linux", reason="signals and /proc as on Linux")


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """(sequence folder, hull PLY folder, tiny CNN checkpoint)."""
    from studio.canonical.checkpoint import save_checkpoint
    from studio.canonical.model import ModelConfig, build_model

    root = tmp_path_factory.mktemp("interrupts")
    meshes = [capsule_person(g=(0.1 * f, 0.0), arm_raise=0.3 + 0.2 * f) for f in range(4)]
    write_mask_sequence(root / "seq", ring_cameras(3, image_size=(96, 72)), meshes)
    for f, (v, faces) in enumerate(meshes):
        write_ply(root / "hulls" / f"{f:06d}.ply", Mesh(v, faces))
    cfg = ModelConfig(n=32, n_down=2, latent_kernel=3, base_channels=4, latent_channels=8)
    ckpt = save_checkpoint(root / "m.pt", build_model(cfg), cfg, meta={"pad": 1.3})
    return root / "seq", root / "hulls", ckpt


def studio_command() -> list[str]:
    script = Path(sys.executable).with_name("studio")
    return [str(script)] if script.is_file() else [sys.executable, "-m", "studio.cli"]


def process_args(tiny, out, *extra) -> list[str]:
    seq, _, ckpt = tiny
    return ["process", str(seq), "--out", str(out), "--checkpoint", str(ckpt), "--preset", "tiny",
            "--samples", "1", "--no-report", "--temporal", "none", *extra]


def render_args(tiny, out, *extra) -> list[str]:
    seq, hulls, _ = tiny
    return ["render", "sequence", str(seq), "--out", str(out), "--lights", "1.5", "-2.5", "2.6",
            "--hull", str(hulls), "--variants", "none", "hull", *extra]


def recon_args(tiny, out, *extra) -> list[str]:
    return ["recon", str(tiny[0]), "--out", str(out), *extra]


class Run:
    """``studio ARGS`` as a subprocess whose output lines are collected as they come."""

    def __init__(self, args: list[str], prefix: list[str] = ()):
        self.lines: list[str] = []
        self.proc = subprocess.Popen([*prefix, *studio_command(), *args], stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True, env={**os.environ, "COLUMNS": "300"},
                                     preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        for line in self.proc.stdout:
            self.lines.append(line.rstrip("\n"))

    def wait_for(self, pattern: str, timeout: float = 60.0) -> None:
        """Until a line matches ``pattern`` (a regex)."""
        self._until(lambda: any(re.search(pattern, l) for l in self.lines), timeout, pattern)

    def wait_for_library(self, name: str, timeout: float = 60.0) -> None:
        """Until the shared library of Python package ``name`` is mapped: its import is under way."""
        def mapped():
            try:
                return f"/{name}/" in Path(f"/proc/{self.proc.pid}/maps").read_text()
            except OSError:
                return False
        self._until(mapped, timeout, f"{name} loaded")

    def _until(self, cond, timeout, what):
        t0 = time.monotonic()
        while not cond():
            if self.proc.poll() is not None or time.monotonic() - t0 > timeout:
                self.proc.kill()
                raise AssertionError(f"never saw {what!r}; output:\n" + "\n".join(self.lines))
            time.sleep(0.01)

    def stop(self, signum) -> float:
        """Send ``signum``; the seconds until the process ended."""
        t0 = time.monotonic()
        self.proc.send_signal(signum)
        try:
            self.proc.wait(timeout=15)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
        self._reader.join(5)
        return time.monotonic() - t0

    def finish(self, timeout: float = 120) -> int:
        self.proc.wait(timeout=timeout)
        self._reader.join(5)
        return self.proc.returncode

    @property
    def output(self) -> str:
        return "\n".join(self.lines)


def assert_valid_outputs(folder: Path) -> dict:
    """Every file in ``folder`` is complete (no temporary files; images, JSON and meshes read back);
    returns the run's marker."""
    files = [p for p in folder.rglob("*") if p.is_file()]
    assert files, f"{folder} is empty"
    assert not [p for p in files if p.name.startswith(".")], "temporary files left behind"
    for p in files:
        if p.suffix == ".png":
            assert cv2.imread(str(p), cv2.IMREAD_UNCHANGED) is not None, p
        elif p.suffix == ".json":
            json.loads(p.read_text())
        elif p.suffix == ".ply":
            assert read_ply(p).n_faces > 0, p
    return json.loads((folder / MARKER).read_text())


def assert_one_line(run: Run, key: str) -> str:
    """The output has no traceback and exactly one line with ``key``; returns it."""
    assert "Traceback" not in run.output, run.output
    hits = [l for l in run.lines if key in l]
    assert len(hits) == 1, run.output
    return hits[0]


STAGES = {  # stage -> (command, its extra arguments, how to know the stage has started, the signal)
    "carving (SIGINT)": ("recon", ["--resolution", "256"], ("line", r"visual hulls: \d worker"), signal.SIGINT),
    "carving (SIGTERM)": ("recon", ["--resolution", "256"], ("line", r"visual hulls: \d worker"), signal.SIGTERM),
    "cnn": ("process", ["--resolution", "32"], ("line", r"hull\(s\) \(carving"), signal.SIGINT),
    "bpy import": ("render", ["--preset", "tiny", "--no-masks"], ("library", "bpy"), signal.SIGINT),
    "open3d import": ("render", ["--preset", "tiny"], ("library", "open3d"), signal.SIGINT),
    "cycles render": ("render", ["--preset", "preview", "--samples", "64", "--no-masks"],
                      ("line", r"render \(cycles\)"), signal.SIGINT),
}


def children(pid: int) -> list[int]:
    """The processes whose parent is ``pid`` (from /proc)."""
    found = []
    for d in Path("/proc").iterdir():
        try:
            if d.name.isdigit() and int((d / "stat").read_text().rsplit(")", 1)[1].split()[1]) == pid:
                found.append(int(d.name))
        except (OSError, ValueError, IndexError):
            continue
    return found


@pytest.mark.parametrize("stage", list(STAGES))
def test_an_interrupt_stops_the_run_at_once_with_one_line_and_valid_files(tiny, tmp_path, stage):
    command, extra, (kind, what), signum = STAGES[stage]
    out = tmp_path / "out"
    args = {"process": process_args, "render": render_args, "recon": recon_args}[command](tiny, out, *extra)
    run = Run(args)
    run.wait_for(what) if kind == "line" else run.wait_for_library(what)
    if stage.startswith("carving"):  # the line comes just before the workers start
        run._until(lambda: children(run.proc.pid), 30, "hull workers")
    workers = children(run.proc.pid) if stage.startswith("carving") else []
    seconds = run.stop(signum)
    assert run.proc.returncode == 128 + signum, run.output
    assert seconds < STOP_S, f"{stage}: {seconds:.2f} s to stop"
    line = assert_one_line(run, "interrupted")
    assert line.startswith(f"interrupted ({signal.Signals(signum).name})")
    if out.exists():
        marker = assert_valid_outputs(out)
        assert marker["status"] == "interrupted" and MARKER in line and str(out) in line
    if stage.startswith("carving"):
        assert workers, "the hulls ran in no worker process"
        assert not [w for w in workers if Path(f"/proc/{w}").exists()], "a hull worker outlived the run"


# ----- the file system: a full disk, a read-only one ------------------------------------------


def in_tmpfs(tmp_path: Path, options: str, args: list[str]) -> tuple[Run, Path]:
    """Run ``studio ARGS`` (``MNT`` in them stands for the mount point) over a tmpfs mounted with
    ``options`` in a private mount namespace; returns the finished run and a copy of the tmpfs."""
    if shutil.which("unshare") is None:
        pytest.skip("no unshare(1) here")
    mnt, copy = tmp_path / "mnt", tmp_path / "copy"
    mnt.mkdir()
    copy.mkdir()
    script = ('mount -t tmpfs -o "$1" tmpfs "$2" || exit 99; m="$2"; c="$3"; shift 3; "$@"; rc=$?; '
              'cp -a "$m/." "$c/"; exit $rc')
    args = [a.replace("MNT", str(mnt)) for a in args]
    run = Run(args, prefix=["unshare", "-rm", "sh", "-c", script, "sh", options, str(mnt), str(copy)])
    if run.finish() == 99 or "unshare:" in run.output:
        pytest.skip(f"cannot mount a tmpfs here: {run.output.strip()[:200]}")
    return run, copy


def test_a_full_disk_stops_the_run_with_one_line_and_keeps_valid_files(tiny, tmp_path):
    run, copy = in_tmpfs(tmp_path, "size=96k", recon_args(tiny, "MNT/out", "--resolution", "48", "--workers", "2"))
    assert run.proc.returncode == 1, run.output
    line = assert_one_line(run, "error:")
    assert "no space left on the device" in line and MARKER in line and "/out" in line
    marker = assert_valid_outputs(copy / "out")
    assert marker["status"] == "failed" and "scene" in marker["stages_done"]
    assert (copy / "out" / "scene.json").is_file()


def test_a_read_only_file_system_is_refused_before_any_work(tiny, tmp_path):
    run, copy = in_tmpfs(tmp_path, "ro,size=64k", process_args(tiny, "MNT/out"))
    assert run.proc.returncode == 1, run.output
    line = assert_one_line(run, "error:")
    assert "read-only file system" in line and "nothing was written" in line
    assert "process:" not in run.output  # no stage ran
    assert list(copy.iterdir()) == []


# ----- --force over an earlier output -------------------------------------------------------


def test_force_over_an_earlier_run_leaves_only_the_new_runs_files(tiny, tmp_path):
    from studio.cli import main

    out = tmp_path / "out"
    args = process_args(tiny, out, "--resolution", "32", "--no-render", "--workers", "1")
    assert main([*args, "--frames", "0", "1"]) == 0
    assert {p.stem for p in out.rglob("00000*.p*")} == {"000000", "000001"}
    assert main([*args, "--frames", "0", "--force"]) == 0
    assert {p.stem for p in out.rglob("00000*.p*")} == {"000000"}  # meshes, shadows, textures
    scores = json.loads((out / "scores.json").read_text())
    assert [r["frame"] for r in scores["frames"]] == [0]
    assert [p.name for p in tmp_path.iterdir()] == ["out"] and not (out / MARKER).exists()


def test_an_interrupted_force_run_leaves_the_earlier_output_as_it_was(tiny, tmp_path, monkeypatch, capsys):
    from studio.cli import main
    from studio.pipeline import process

    out = tmp_path / "out"
    args = process_args(tiny, out, "--resolution", "32", "--no-render", "--workers", "1", "--frames", "0", "1")
    assert main(args) == 0
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(process, "run_cnn_stage", interrupted)
    capsys.readouterr()
    assert main([*args, "--force"]) == 130
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert line.startswith("interrupted (SIGINT): stopped after the recon stage") and "unchanged" in line
    assert {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
    staging = tmp_path / "out.incomplete"
    marker = assert_valid_outputs(staging)
    assert marker["status"] == "interrupted" and marker["stages_done"] == ["scene", "recon"]
    monkeypatch.undo()
    assert main(["--traceback", *args, "--force"]) == 0  # the staging folder is cleared and reused
    assert [p.name for p in tmp_path.iterdir()] == ["out"]
    capsys.readouterr()
    assert main(args) == 0  # without --force: the run is updated in place, every frame reused
    err = " ".join(capsys.readouterr().err.split())
    assert "nothing changed since the run of" in err and "reused 2 of 2 frames" in err


def test_an_unfinished_run_is_named_as_such(tiny, tmp_path, capsys):
    from studio.cli import main

    out = tmp_path / "out"
    out.mkdir()
    (out / MARKER).write_text(json.dumps({"status": "failed", "stopped": {"when": "after the recon stage"}}))
    assert main(process_args(tiny, out)) == 1
    err = capsys.readouterr().err.strip()
    assert "holds an unfinished run" in err and "failed after the recon stage" in err and "--force" in err
