"""``studio bench runs``: long sequences through ``studio process``, locally, on Dask, resumed, and scaled.

Every run is a separate ``studio process`` process (``python -m studio.cli``), timed from outside
with its peak memory: the summed resident set of the process and all its children (forked
workers, Dask's nannies and workers), sampled every 0.1 s with psutil. Stage times come from the
run's own ``scores.json``. On the first sequence:

- **pools**: ``serial`` (``--workers 1``), ``local`` (the forked hull workers, one per core) and
  ``dask`` (``--scheduler local:2``, a LocalCluster of 2 worker processes); per run the wall
  seconds, seconds per frame per stage, peak memory, the speed-up against ``serial``, and the
  files whose results differ from ``serial``'s (:func:`studio.bench.compare_runs.differences`:
  [] means identical scores, meshes, textures, renders and videos);
- **rerun**: the same command again on the ``serial`` output: its wall seconds (nothing changed);
- **interrupted**: a fresh run sent SIGINT once about half the frames' hulls are recorded, then
  the same command again: the frames redone per stage, and the differences from ``serial``.

``--scaling SEQ ...``: the same ``local`` run on longer sequences (e.g. 480 frames of the same
take); seconds per frame and peak memory against the first sequence's.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from calib.errors import InputError
from calib.fileio import check_writable
from reports.charts import pyplot, save_figure
from studio.bench.compare_runs import differences
from studio.bench.publish import load_average, machine_info, publish
from studio.console import get_console, info, table

POOLS = {"serial": ["--workers", "1"], "local": [], "dask": ["--scheduler", "local:2"]}


class PeakMemory:
    """The peak summed RSS (bytes) of a process and its descendants, sampled in a thread."""

    def __init__(self, pid: int, every_s: float = 0.1):
        import psutil

        self.proc, self.peak, self.every_s = psutil.Process(pid), 0, every_s
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        import psutil

        while not self._stop.is_set():
            try:
                procs = [self.proc] + self.proc.children(recursive=True)
                total = 0
                for p in procs:
                    try:
                        total += p.memory_info().rss
                    except psutil.Error:
                        pass
                self.peak = max(self.peak, total)
            except psutil.Error:
                return
            self._stop.wait(self.every_s)

    def stop(self) -> int:
        self._stop.set()
        self._thread.join()
        return self.peak


def run_studio_process(args: list[str], stop_when=None) -> dict:
    """Run ``studio process ARGS`` in a subprocess: {wall_s, peak_mb, rc, err}; ``stop_when()``,
    polled every 0.05 s, sends SIGINT once it is true."""
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "studio.cli", "process", *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, env={**os.environ, "COLUMNS": "200"})
    mem = PeakMemory(proc.pid)
    err_chunks: list[str] = []
    reader = threading.Thread(target=lambda: err_chunks.append(proc.stderr.read()), daemon=True)
    reader.start()
    while proc.poll() is None:
        if stop_when is not None and stop_when():
            proc.send_signal(signal.SIGINT)
            stop_when = None
        time.sleep(0.05)
    reader.join()
    return {"wall_s": round(time.perf_counter() - t0, 2), "peak_mb": round(mem.stop() / 2**20, 1),
            "rc": proc.returncode, "err": "".join(err_chunks)}


def redone(err: str) -> dict[str, int] | None:
    """stage -> frames redone, from a resumed run's console line (None if it says none)."""
    m = re.search(r"frames redone: ([^)]*)\)", " ".join(err.split()))
    if not m or m.group(1) == "none":
        return None
    return {stage: int(n) for stage, n in (p.split() for p in m.group(1).split(", "))}


def _stages(out: Path) -> dict:
    """The run's stage seconds, seconds per frame per stage, and the per-frame work alone: each
    stage's seconds per frame without the render's one-off scene build (render.json)."""
    scores = json.loads((out / "scores.json").read_text())
    timings, n = scores["timings"], max(len(scores["frames"]), 1)
    render = out / "render" / "render.json"
    build = json.loads(render.read_text())["build_seconds"] if render.is_file() else 0.0
    work = {k: round((v - (build if k == "render" else 0.0)) / n, 4) for k, v in timings["stages_s"].items()
            if k != "scene"}
    return {"stages_s": timings["stages_s"], "per_frame_s": timings["per_frame_s"], "render_build_s": build,
            "per_frame_work_s": work}


def _checked(name: str, r: dict) -> dict:
    if r["rc"] != 0:
        raise InputError(f"bench runs: the {name} run failed (rc {r['rc']}): {r['err'].strip().splitlines()[-1:]}")
    return r


def pool_runs(seq: Path, work: Path, extra: list[str], pools) -> dict:
    results = {}
    for name in pools:
        out = work / name
        info(f"bench runs: {name} ({' '.join(POOLS[name]) or 'default workers'})")
        r = _checked(name, run_studio_process([str(seq), "--out", str(out), *extra, *POOLS[name]]))
        results[name] = {"wall_s": r["wall_s"], "peak_mb": r["peak_mb"], **_stages(out)}
    base = results[pools[0]]
    for name, r in results.items():
        r["speedup_vs_serial"] = round(base["wall_s"] / r["wall_s"], 3)
        r["stage_speedup_vs_serial"] = {k: round(base["stages_s"][k] / v, 3) for k, v in r["stages_s"].items()
                                        if v > 0 and base["stages_s"].get(k)}
        r["differences_from_serial"] = differences(work / pools[0], work / name)
    return results


def rerun(seq: Path, work: Path, extra: list[str]) -> dict:
    r = _checked("rerun", run_studio_process([str(seq), "--out", str(work / "serial"), *extra, *POOLS["serial"]]))
    return {"wall_s": r["wall_s"], "peak_mb": r["peak_mb"], "said": _said(r["err"], "process: nothing changed")}


def _said(err: str, start: str) -> str | None:
    text = " ".join(err.split())
    i = text.find(start)
    return None if i < 0 else text[i:i + 220]


def interrupted(seq: Path, work: Path, extra: list[str], n_frames: int) -> dict:
    out = work / "interrupted"
    records = out / "cache" / "recon"
    stop = lambda: records.is_dir() and len(list(records.glob("*.pkl"))) >= n_frames // 2  # noqa: E731
    first = run_studio_process([str(seq), "--out", str(out), *extra], stop_when=stop)
    done_before = len(list(records.glob("*.pkl")))
    second = _checked("continued", run_studio_process([str(seq), "--out", str(out), *extra]))
    return {"rc_interrupted": first["rc"], "stopped_with": (first["err"].strip().splitlines() or [""])[-1][:300],
            "hull_records_before": done_before, "redone": redone(second["err"]), "wall_s_continued": second["wall_s"],
            "differences_from_serial": differences(work / "serial", out)}


def scaling(seqs: list[Path], work: Path, extra: list[str], first: dict, n_first: int) -> list[dict]:
    rows = [{"sequence": "first", "frames": n_first, "s_per_frame": round(first["wall_s"] / n_first, 4),
             "peak_mb": first["peak_mb"], **{k: first[k] for k in ("stages_s", "per_frame_s", "render_build_s",
                                                                    "per_frame_work_s")}}]
    for i, seq in enumerate(seqs):
        out = work / f"scaling{i}"
        n = _frame_count(seq)
        info(f"bench runs: scaling, {seq} ({n} frames)")
        r = _checked(f"scaling {seq}", run_studio_process([str(seq), "--out", str(out), *extra]))
        rows.append({"sequence": str(seq), "frames": n, "s_per_frame": round(r["wall_s"] / n, 4),
                     "peak_mb": r["peak_mb"], **_stages(out)})
        shutil.rmtree(out, ignore_errors=True)
    for r in rows[1:]:
        r["s_per_frame_ratio"] = round(r["s_per_frame"] / rows[0]["s_per_frame"], 3)
        w0, w = rows[0]["per_frame_work_s"], r["per_frame_work_s"]
        r["work_per_frame_ratio"] = round(sum(w.values()) / sum(w0.values()), 3)
        r["peak_mb_growth"] = round(r["peak_mb"] / rows[0]["peak_mb"] - 1, 3)
    return rows


def _frame_count(seq: Path) -> int:
    from studio.sequence import open_sequence

    return len(open_sequence(seq).frames)


def run_bench_runs(cfg) -> dict:
    out = Path(cfg.out)
    if not cfg.force:
        check_writable(out)
        check_writable(out.with_suffix(".png"))
    n = _frame_count(Path(cfg.seq_dir))
    extra = ["--render-mode", cfg.render_mode, "--preset", cfg.preset, *(["--no-report"] if not cfg.report else [])]
    load = load_average()
    with tempfile.TemporaryDirectory(prefix="studio-bench-runs-") as tmp:
        work = Path(tmp)
        pools = pool_runs(Path(cfg.seq_dir), work, extra, list(POOLS))
        results = {"pools": pools, "rerun": rerun(Path(cfg.seq_dir), work, extra),
                   "interrupted": interrupted(Path(cfg.seq_dir), work, extra, n)}
        results["scaling"] = scaling([Path(s) for s in cfg.scaling], work, extra, pools["local"], n)
    doc = {"bench": "runs", "sequence": str(cfg.seq_dir), "frames": n, "options": extra,
           "load_average_before": load, "machine": machine_info("dask", "distributed", "torch", "bpy"),
           "results": results}
    _say(results)
    return publish(out, doc, chart)


def _say(results: dict) -> None:
    rows = [[name, f"{r['wall_s']:.1f}", f"{r['speedup_vs_serial']:.2f}x", f"{r['peak_mb']:.0f}",
             ", ".join(f"{k} {v:.3f}" for k, v in r["per_frame_s"].items()),
             "identical" if not r["differences_from_serial"] else f"{len(r['differences_from_serial'])} differ"]
            for name, r in results["pools"].items()]
    get_console().print(table("studio process runs", ["pool", "wall s", "vs serial", "peak MB", "s/frame per stage",
                                                      "results"], rows))
    info(f"rerun, nothing changed: {results['rerun']['wall_s']:.2f} s")
    it = results["interrupted"]
    info(f"interrupted with {it['hull_records_before']} hulls recorded; continued: redone {it['redone']}; "
         f"{'identical to serial' if not it['differences_from_serial'] else it['differences_from_serial']}")
    for r in results["scaling"][1:]:
        info(f"scaling: {r['frames']} frames: {r['s_per_frame']:.3f} s/frame wall ({r['s_per_frame_ratio']:.2f}x), "
             f"per-frame work {sum(r['per_frame_work_s'].values()):.3f} s ({r['work_per_frame_ratio']:.2f}x), "
             f"peak {r['peak_mb']:.0f} MB ({100 * r['peak_mb_growth']:+.0f}%)")


def chart(results: dict, png: Path) -> None:
    """Seconds per frame by stage for each pool (stacked), and peak memory against the frame count."""
    plt = pyplot()
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    pools = results["pools"]
    stages = [k for k in next(iter(pools.values()))["per_frame_s"]]
    names = list(pools)
    bottom = [0.0] * len(names)
    for st in stages:
        vals = [pools[n]["per_frame_s"].get(st, 0.0) for n in names]
        a.bar(names, vals, bottom=bottom, label=st)
        bottom = [x + y for x, y in zip(bottom, vals)]
    for i, n in enumerate(names):
        a.text(i, bottom[i], f"{pools[n]['peak_mb']:.0f} MB", ha="center", va="bottom", fontsize=8)
    a.set_ylabel("seconds per frame (stage times)")
    a.set_title("studio process: serial, forked workers, Dask LocalCluster")
    a.legend(fontsize=7)
    rows = results["scaling"]
    frames = [r["frames"] for r in rows]
    b.plot(frames, [r["s_per_frame"] for r in rows], "o:", color="grey", label="wall / frames (with start-up)")
    for st in rows[0]["per_frame_work_s"]:
        b.plot(frames, [r["per_frame_work_s"].get(st, 0.0) for r in rows], "o-", label=f"{st} per frame")
    b.legend(fontsize=7, loc="upper center")
    b.set_xlabel("frames")
    b.set_ylabel("seconds per frame (render without its one-off build)")
    b2 = b.twinx()
    b2.plot([r["frames"] for r in rows], [r["peak_mb"] for r in rows], "s--", color="C3", label="peak MB")
    b2.set_ylabel("peak memory (MB)")
    b2.set_ylim(bottom=0)
    b.set_ylim(bottom=0)
    b.set_title("scaling with the frame count")
    fig.tight_layout()
    save_figure(fig, png)
