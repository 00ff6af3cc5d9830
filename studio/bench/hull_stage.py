"""``studio bench hull-stage``: where the hull (recon) stage of ``studio process`` spends its time, per frame.

Everything runs on the scene and plan the stage itself uses (:func:`studio.pipeline.scene.build_scene`,
:func:`studio.pipeline.hull_stage.plan_hull`). Each of ``repeat`` passes over the frames times:

* the pieces, one after the other, with the recon functions :func:`~studio.pipeline.hull_stage.hull_frame`
  calls (masks, bounds, carve, pieces, silhouette distances, surface field + marching cubes, Taubin,
  g and h, decimation, canonical shadows, outside report) plus the outputs ``run_hull_stage`` writes;
* :func:`~studio.pipeline.hull_stage.hull_frame` end to end per frame (masks read before, nothing written);
* :func:`~studio.pipeline.hull_stage.run_hull_stage` end to end (plan, masks, frames, outputs), in seconds
  per frame: the number the 0.3 s target of issue 11 is about; with the default worker processes (one per
  core, :mod:`studio.pipeline.parallel`) and, as the baseline in the same pass, in one process.

A piece's "warm" time is its fastest pass (ms per frame, mean over the frames), its "first pass" what
one run pays (lazy imports, first calls, cold caches). The one-off costs are the scene build, the
resolution probe (``plan_hull``'s coarse hull) and the imports, timed in a fresh interpreter.
The baseline measured in the same run is the carving itself: the fraction of the stage spent outside
carving and the stage's cost in carvings, and (``--open3d``) open3d's ``VoxelGrid.carve_silhouette``
on the first frame's grid. The machine is shared: the 1-minute load average is recorded before and
after; compare ratios, not absolute times across runs.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from calib.fileio import check_writable, write_image_atomic
from calib.virtual import CanonicalFrame
from recon.carve import outside_report
from recon.components import supported_pieces
from recon.frame import carve_frame, hull_root
from recon.mesh import Mesh, crop, decimate, marching_cubes, taubin, write_ply
from recon.resolution import DECIMATION_SLACK
from recon.shadow import canonical_shadow
from recon.surface import SilhouetteDistance
from reports.charts import pyplot, save_figure
from studio.bench.publish import load_average, machine_info, publish
from studio.console import info, table
from studio.pipeline.hull_stage import HullConfig, hull_frame, plan_hull, run_hull_stage
from studio.pipeline.parallel import cpu_workers
from studio.pipeline.scene import SceneRequest, build_scene

TARGET_S_PER_FRAME = 0.3  # issue 11: the recon stage at 128^3 with 8 cameras, meshing and shadows included

PIECES = ("masks", "bounds", "carve", "pieces", "silhouette distances", "surface field + marching cubes",
          "taubin", "g, h (hull_root)", "decimate", "canonical shadows", "outside report", "write outputs")

# what every run of the stage imports, in the order it first needs them (timed cumulatively, fresh interpreter)
IMPORTS = ("numpy", "cv2", "scipy.ndimage", "skimage.measure", "fast_simplification", "recon.frame",
           "recon.mesh", "recon.shadow", "studio.sequence", "studio.pipeline.hull_stage")
HEAVY = ("scipy.ndimage", "scipy.optimize", "scipy.sparse", "cv2", "skimage.measure", "numba", "trimesh",
         "open3d", "fast_simplification", "torch")
VERSIONS = ("numpy", "scipy", "opencv-contrib-python-headless", "opencv-python", "scikit-image",
            "fast_simplification", "numba", "open3d")


class _Laps:
    """Milliseconds between successive calls, added to ``into[name]``."""

    def __init__(self, into: dict[str, float]):
        self.into, self.t = into, time.perf_counter()

    def __call__(self, name: str) -> None:
        now = time.perf_counter()
        self.into[name] = self.into.get(name, 0.0) + 1e3 * (now - self.t)
        self.t = now


def frame_pieces(scene, plan, f: int, out: Path | None, ms: dict[str, float]) -> dict:
    """One frame of the stage, piece by piece as :func:`hull_frame` and ``run_hull_stage`` run it; adds
    each piece's milliseconds to ``ms``; returns the frame's sizes (voxels, triangles)."""
    cams, cfg, opt = scene.hull_cams(), plan.config, plan.options
    lap = _Laps(ms)
    masks = [scene.seq.mask(n, f) for n in scene.hull_cameras]
    lap("masks")
    hull, carve_ms = carve_frame(cams, masks, opt, scene.floor, where=f"frame {f}: ")
    lap("bounds")  # bounds, grid and mask checks: carve_frame less its carve
    ms["bounds"] -= carve_ms["carve"]
    ms["carve"] = ms.get("carve", 0.0) + carve_ms["carve"]
    pieces = supported_pieces(hull.occupancy, hull.grid, cams)
    lap("pieces")
    distance = SilhouetteDistance(cams, masks, opt.outside == "keep") if opt.subvoxel else None
    lap("silhouette distances")
    occ, sub = crop(pieces.occupancy, hull.grid)
    mesh = marching_cubes(occ, sub, distance)
    lap("surface field + marching cubes")
    mesh = decimate(taubin(mesh, opt.smooth), opt.budget)  # hull_mesh's decimation: none at budget 0
    lap("taubin")
    g, h = hull_root(cams, masks, scene.floor, pieces, hull.grid, mesh, opt.outside)
    lap("g, h (hull_root)")
    n_before = mesh.n_faces
    if cfg.decimate:
        mesh = decimate(mesh, plan.resolution.triangle_budget(mesh.area()), DECIMATION_SLACK)
    mesh = Mesh(mesh.vertices.astype(np.float32).astype(float), mesh.faces)
    lap("decimate")
    frame = CanonicalFrame(g, h, n=cfg.texture_size, pad=cfg.pad, up=scene.up)
    shadows = [canonical_shadow(mesh.vertices, mesh.faces, frame, L) for L in scene.light_positions]
    lap("canonical shadows")
    outside_report(hull, cams, max_points=5000)
    lap("outside report")
    if out is not None:
        user = mesh if scene.to_world.is_identity else Mesh(scene.to_user(mesh.vertices), mesh.faces)
        write_ply(out / "meshes" / f"{f:06d}.ply", user)
        for name, s in zip(scene.light_names, shadows):
            write_image_atomic(out / "shadows" / name / f"{f:06d}.png", np.asarray(s, np.uint8) * 255)
    lap("write outputs")
    return {"frame": f, "n_voxels": hull.n_voxels, "dims": list(hull.grid.dims),
            "voxel_size_m": hull.grid.voxel_size, "triangles_before": n_before, "triangles": mesh.n_faces}


def import_costs(modules=IMPORTS) -> dict[str, float]:
    """Milliseconds each of ``modules`` adds when imported in this order by a fresh interpreter."""
    code = ("import json, sys, time\nout = {}\n"
            f"for name in {list(modules)!r}:\n"
            "    t = time.perf_counter(); __import__(name); out[name] = 1e3 * (time.perf_counter() - t)\n"
            "print(json.dumps(out))\n")
    root = str(Path(__file__).resolve().parents[2])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([root, os.environ.get("PYTHONPATH", "")])}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def _open3d_baseline(scene, plan, f: int) -> dict | None:
    """open3d's carve_silhouette on frame ``f``'s grid (best of 2, after a warm-up), or None without open3d."""
    try:
        from studio.bench.open3d_reference import open3d_carve
        import open3d  # noqa: F401
    except ImportError:
        return None
    cams = scene.hull_cams()
    masks = [scene.seq.mask(n, f) for n in scene.hull_cameras]
    hull, _ = carve_frame(cams, masks, plan.options, scene.floor)
    open3d_carve(cams[:2], masks[:2], replace(hull.grid, dims=(8, 8, 8)))  # import and first call
    best, stages = np.inf, {}
    for _ in range(2):
        st: dict = {}
        t = time.perf_counter()
        open3d_carve(cams, masks, hull.grid, keep_outside=plan.options.outside == "keep", timings=st)
        dt = 1e3 * (time.perf_counter() - t)
        if dt < best:
            best, stages = dt, st
    return {"frame": f, "dims": list(hull.grid.dims), "open3d_ms": best, "open3d_stages_ms": stages}


def _per_frame(passes: list[dict[str, float]], n: int) -> dict:
    """Per piece: warm (fastest pass), median and first-pass ms per frame."""
    return {k: {"warm_ms": min(p[k] for p in passes) / n, "median_ms": float(np.median([p[k] for p in passes])) / n,
                "first_pass_ms": passes[0][k] / n} for k in PIECES}


def run_bench_hull_stage(cfg) -> dict:
    """``cfg``: :class:`studio.commands.bench_hull.BenchHullStageConfig` (any object with its fields)."""
    out = Path(cfg.out)
    check_writable(out, cfg.force)
    load_before = load_average()
    imports = import_costs()
    hull_cfg = HullConfig(resolution=cfg.resolution, texture_size=cfg.texture_size)

    t = time.perf_counter()
    scene = build_scene(SceneRequest(seq_dir=Path(cfg.seq_dir), frames=cfg.frames))
    scene_ms = 1e3 * (time.perf_counter() - t)
    t = time.perf_counter()
    plan = plan_hull(scene, hull_cfg)
    probe_ms = 1e3 * (time.perf_counter() - t)
    frames, n = list(scene.frames), len(scene.frames)

    piece_passes, hull_frame_passes, stage_s, serial_s, sizes = [], [], [], [], []
    workers = cpu_workers(n)
    with tempfile.TemporaryDirectory(prefix="bench_hull_") as tmp:
        for rep in range(max(1, cfg.repeat)):
            ms: dict[str, float] = {}
            rows = [frame_pieces(scene, plan, f, Path(tmp) / "pieces", ms) for f in frames]
            piece_passes.append(ms)
            sizes = sizes or rows
            total = 0.0
            for f in frames:
                masks = [scene.seq.mask(n_, f) for n_ in scene.hull_cameras]
                t = time.perf_counter()
                hull_frame(scene, plan, f, masks)
                total += 1e3 * (time.perf_counter() - t)
            hull_frame_passes.append(total / n)
            for runs, w in ((stage_s, workers), (serial_s, 1)):
                stage_out = Path(tmp) / f"stage{rep}_{w}"
                t = time.perf_counter()
                result = run_hull_stage(scene, hull_cfg, stage_out, workers=w)
                runs.append((time.perf_counter() - t) / max(1, len(result.frames)))
                shutil.rmtree(stage_out, ignore_errors=True)
            info(f"pass {rep + 1}/{cfg.repeat}: pieces {sum(ms.values()) / n:.0f} ms/frame, hull_frame "
                 f"{hull_frame_passes[-1]:.0f} ms/frame, run_hull_stage {1e3 * stage_s[-1]:.0f} ms/frame "
                 f"({workers} workers), {1e3 * serial_s[-1]:.0f} ms/frame (one process)")
    heavy = [m for m in HEAVY if m in sys.modules]  # what the stage (and this bench) loaded, before open3d
    o3d = _open3d_baseline(scene, plan, frames[0]) if cfg.open3d else None
    load_after = load_average()

    pieces = _per_frame(piece_passes, n)
    warm_total = sum(p["warm_ms"] for p in pieces.values())
    first_total = sum(p["first_pass_ms"] for p in pieces.values())
    stage = {"median_s": float(np.median(stage_s)), "min_s": float(np.min(stage_s)), "passes_s": stage_s,
             "workers": workers}
    serial = {"median_s": float(np.median(serial_s)), "min_s": float(np.min(serial_s)), "passes_s": serial_s,
              "workers_speedup": float(np.median(serial_s) / np.median(stage_s))}
    carve_ms = pieces["carve"]["warm_ms"]
    hull_frame_ms = {"warm_ms": float(np.min(hull_frame_passes)), "median_ms": float(np.median(hull_frame_passes)),
                     "first_pass_ms": hull_frame_passes[0]}
    import_total = sum(imports.values())
    baseline = {
        "carve_warm_ms": carve_ms,
        "fraction_outside_carving": 1.0 - carve_ms / warm_total,
        "stage_in_carvings": 1e3 * stage["median_s"] / carve_ms,
        "hull_frame_in_carvings": hull_frame_ms["warm_ms"] / carve_ms,
    }
    if o3d is not None:
        baseline.update(open3d=o3d, stage_vs_open3d_carve=1e3 * stage["median_s"] / o3d["open3d_ms"],
                        carve_speedup_over_open3d=o3d["open3d_ms"] / carve_ms)
    doc = {
        "command": (f"studio bench hull-stage {cfg.seq_dir} --repeat {cfg.repeat} --resolution {cfg.resolution}"
                    + (f" --frames {' '.join(map(str, cfg.frames))}" if cfg.frames else "")
                    + ("" if cfg.open3d else " --no-open3d")),
        "sequence": str(cfg.seq_dir), "frames": frames, "cameras": len(scene.hull_cameras),
        "image_size": list(scene.seq.rig[scene.hull_cameras[0]].image_size), "lights": len(scene.lights),
        "resolution": cfg.resolution, "texture_size": cfg.texture_size, "repeat": cfg.repeat,
        "target_s_per_frame": TARGET_S_PER_FRAME,
        "results": [{"piece": k, **v} for k, v in pieces.items()],
        "pieces_total_ms": {"warm_ms": warm_total, "first_pass_ms": first_total},
        "hull_frame_ms": hull_frame_ms,
        "run_hull_stage_s_per_frame": stage,
        "run_hull_stage_one_process_s_per_frame": serial,
        "meets_target": stage["median_s"] <= TARGET_S_PER_FRAME,
        "one_off_ms": {"scene build": scene_ms, "resolution probe (plan_hull)": probe_ms,
                       "imports (fresh interpreter)": import_total},
        "imports_ms": imports,
        "one_run_estimate_ms_per_frame": {
            "first_pass_plus_probe": first_total + probe_ms / n,
            "plus_scene_build": first_total + (probe_ms + scene_ms) / n,
            "plus_imports": first_total + (probe_ms + scene_ms + import_total) / n},
        "baseline": baseline, "frame_sizes": sizes,
        "heavy_modules_loaded": heavy,
        "load_average_1min": [load_before, load_after], **machine_info(*VERSIONS),
    }
    doc["versions"] = {k: v for k, v in doc["versions"].items() if v is not None}
    _print_summary(doc)
    return publish(out, doc, lambda _, path: hull_chart(doc, path))


def _print_summary(doc: dict) -> None:
    from studio.console import get_console

    rows = [(r["piece"], f"{r['warm_ms']:.1f}", f"{r['first_pass_ms']:.1f}") for r in doc["results"]]
    tot = doc["pieces_total_ms"]
    rows.append(("pieces, total", f"{tot['warm_ms']:.1f}", f"{tot['first_pass_ms']:.1f}"))
    hf = doc["hull_frame_ms"]
    rows.append(("hull_frame end to end", f"{hf['warm_ms']:.1f}", f"{hf['first_pass_ms']:.1f}"))
    get_console().print(table(f"hull stage, {doc['cameras']} cameras, {doc['resolution']}^3, {len(doc['frames'])} "
                              "frames (ms per frame)", ["piece", "warm", "first pass"], rows))
    st, b = doc["run_hull_stage_s_per_frame"], doc["baseline"]
    load = doc["load_average_1min"]
    one = doc["run_hull_stage_one_process_s_per_frame"]
    info(f"run_hull_stage: {st['median_s']:.3f} s/frame median, {st['min_s']:.3f} min (target "
         f"{doc['target_s_per_frame']} s) with {st['workers']} worker process(es); {one['median_s']:.3f} s/frame "
         f"in one process (the workers are {one['workers_speedup']:.2f}x faster); carving is "
         f"{100 * (1 - b['fraction_outside_carving']):.0f}% of the pieces, "
         f"the stage costs {b['stage_in_carvings']:.1f} carvings per frame"
         + (f", {b['stage_vs_open3d_carve']:.2f}x one open3d carve_silhouette" if "open3d" in b else "")
         + f"; 1-min load {_load(load[0])} -> {_load(load[1])} on {doc['cpu_count']} CPUs")
    info("one-off: " + ", ".join(f"{k} {v:.0f} ms" for k, v in doc["one_off_ms"].items()))


def _load(x) -> str:
    return "?" if x is None else f"{x:.2f}"


def hull_chart(doc: dict, path) -> None:
    """Left: ms/frame per piece, warm and first pass. Right: the pieces stacked (warm, first pass) beside
    hull_frame and run_hull_stage end to end, against the 0.3 s target."""
    plt = pyplot()
    rows = doc["results"]
    names = [r["piece"] for r in rows]
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.8), gridspec_kw={"width_ratios": [1.1, 1]})
    colours = [plt.get_cmap("tab20").colors[i % 20] for i in range(len(rows))]
    y = np.arange(len(rows))
    a.barh(y - 0.2, [r["warm_ms"] for r in rows], 0.4, color=colours, label="warm (fastest pass)")
    a.barh(y + 0.2, [r["first_pass_ms"] for r in rows], 0.4, color=colours, alpha=0.45, hatch="//",
           label="first pass")
    a.set_yticks(y, names, fontsize=8)
    a.invert_yaxis()
    a.set(xlabel="ms per frame", title="per piece (colours as in the stacked bars)")
    a.grid(axis="x", alpha=0.3)
    a.legend(fontsize=8, loc="lower right")

    bars = ["pieces, warm", "pieces, first pass"]
    for j, key in enumerate(("warm_ms", "first_pass_ms")):
        left = 0.0
        for i, r in enumerate(rows):
            b.barh(j, r[key], left=left, color=colours[i], alpha=1.0 if j == 0 else 0.45, hatch=None if j == 0 else "//")
            left += r[key]
    st, hf = doc["run_hull_stage_s_per_frame"], doc["hull_frame_ms"]
    b.barh(2, hf["warm_ms"], color="0.55")
    b.barh(3, 1e3 * st["median_s"], color="0.3")
    b.plot([1e3 * st["min_s"]], [3], "|", color="gold", mew=2.5, ms=16, label="run_hull_stage, fastest pass")
    b.barh(4, 1e3 * doc["run_hull_stage_one_process_s_per_frame"]["median_s"], color="0.3", alpha=0.45)
    bars += ["hull_frame, warm", f"run_hull_stage, median\n({st['workers']} workers)", "run_hull_stage, median\n(one process)"]
    target = 1e3 * doc["target_s_per_frame"]
    b.axvline(target, color="red", ls="--", lw=1.2, label=f"target {target:.0f} ms")
    b.set_yticks(range(len(bars)), bars, fontsize=8)
    b.invert_yaxis()
    b.set(xlabel="ms per frame", title=f"end to end: {1e3 * st['median_s']:.0f} ms/frame (median of {len(st['passes_s'])})")
    b.grid(axis="x", alpha=0.3)
    for j, v in enumerate([sum(r[k] for r in rows) for k in ("warm_ms", "first_pass_ms")]
                          + [hf["warm_ms"], 1e3 * st["median_s"]]):
        b.text(v, j, f" {v:.0f}", va="center", fontsize=8)
    b.set_xlim(0, 1.12 * max(b.get_xlim()[1], target))
    b.legend(fontsize=7, loc="upper right")
    load = doc["load_average_1min"]
    fig.suptitle(f"hull stage: {doc['cameras']} cameras, {doc['resolution']}^3, {doc['image_size'][0]}x"
                 f"{doc['image_size'][1]}, {len(doc['frames'])} frames, {doc['lights']} light(s); "
                 f"{doc['cpu_count']} CPUs, 1-min load {_load(load[0])} -> {_load(load[1])}", fontsize=9)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
