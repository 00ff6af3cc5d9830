"""Recon benchmarks: carving speed against open3d (``studio bench recon``) and hull accuracy
against the truth of synthetic sequences (``studio bench recon-accuracy``).

Both synthesise their sequences with :mod:`studio.synth` (as ``studio synth sequence``
does) in a temporary folder, or read one given with ``--seq``. ``cfg`` arguments are the
commands' configs (:mod:`studio.commands.bench_recon`): any object with those fields.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from calib.errors import InputError
from calib.fileio import check_writable
from calib.virtual import CanonicalFrame
from recon.bounds import frustum_bounds
from recon.carve import carve
from recon.frame import HullOptions, reconstruct_frame
from recon.grid import Grid
from reports.charts import pyplot, save_figure
from reports.metrics import iou
from studio.bench.open3d_reference import open3d_carve
from studio.bench.publish import publish
from studio.bench.recon_accuracy import OVERLAY_COLOURS, score_frame, shadow_overlay, shadow_scores, summarize
from studio.canonical.light_sampling import appc_lights
from studio.cliargs import parse_size
from studio.console import info, progress
from studio.sequence import open_sequence
from studio.synth.sequence import synthesize_sequence


def synth_sequence(folder: Path, character: str, frames: int, n_cameras: int, size: str,
                   layout: str = "staggered", seed: int = 0) -> Path:
    """Write a masks-only synthetic sequence (``character`` may be 'name:motion') into ``folder``."""
    name, motion = split_character(character)
    synthesize_sequence(folder, name, motion or None, frames, n_cameras, parse_size(size), seed, layout,
                        rgb_cameras=())
    return folder


def split_character(spec: str) -> tuple[str, str | None]:
    """'RobotExpressive:Dance' -> ('RobotExpressive', 'Dance'); 'makehuman:mh00:walk' -> ('makehuman:mh00', 'walk')."""
    parts = spec.split(":")
    k = 2 if parts[0].lower() == "makehuman" else 1
    return ":".join(parts[:k]), (":".join(parts[k:]) or None)


def subset(names: list[str], n: int) -> list[str]:
    """``n`` evenly spaced names of a ring."""
    if n >= len(names):
        return list(names)
    return [names[i] for i in np.linspace(0, len(names), n, endpoint=False).astype(int)]


def _time(fn, repeats: int):
    best, out = np.inf, None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return 1e3 * best, out


def _speed_case(seq, names, frames, res, repeats):
    cams = [seq.rig[n] for n in names]
    rows = {"ours_center_ms": [], "ours_corners_ms": [], "bounds_ms": []}
    for k, f in enumerate(frames):
        masks = [seq.mask(n, f) for n in names]
        tb, (lo, hi) = _time(lambda: frustum_bounds(cams, masks), 1)
        grid = Grid.from_box(lo, hi, res)
        tc, center = _time(lambda: carve(cams, masks, grid, sample="center"), repeats)
        tk, corners = _time(lambda: carve(cams, masks, grid, sample="corners"), repeats)
        rows["bounds_ms"].append(tb)
        rows["ours_center_ms"].append(tc)
        rows["ours_corners_ms"].append(tk)
        if k == 0:  # open3d is slow: first frame only, best of 2 up to 128^3
            stages = {}
            to, ref = _time(lambda: open3d_carve(cams, masks, grid, timings=stages), 2 if res <= 128 else 1)
            first = {"open3d_ms": to, "open3d_stages_ms": dict(stages),
                     "iou_corners_vs_open3d": iou(corners.occupancy, ref, axes=None),
                     "iou_center_vs_open3d": iou(center.occupancy, ref, axes=None), "dims": list(grid.dims),
                     "voxel_size_m": grid.voxel_size, "n_voxels_open3d": int(ref.sum()),
                     "n_voxels_corners": corners.n_voxels, "n_voxels_center": center.n_voxels}
    out = {k: float(np.median(v)) for k, v in rows.items()}
    out.update(first)
    out["speedup_corners"] = out["open3d_ms"] / out["ours_corners_ms"]
    out["speedup_center"] = out["open3d_ms"] / out["ours_center_ms"]
    carve_only = out["open3d_stages_ms"]["carve"]  # the carve_silhouette calls alone (last run)
    out["speedup_corners_vs_carve_calls"] = carve_only / out["ours_corners_ms"]
    out["speedup_center_vs_carve_calls"] = carve_only / out["ours_center_ms"]
    return out


def _warm_up(seq, frame):
    """Import and run both carvers once, so that no timing includes a first-call cost."""
    names = seq.names[:2]
    cams, masks = [seq.rig[n] for n in names], [seq.mask(n, frame) for n in names]
    grid = Grid.from_box([-1, -1, 0], [1, 1, 2], 16)
    carve(cams, masks, grid)
    open3d_carve(cams, masks, grid)


def run_bench_recon(cfg: BenchReconConfig) -> dict:
    check_writable(cfg.out, cfg.force)
    with tempfile.TemporaryDirectory() as tmp:
        root = cfg.seq or synth_sequence(Path(tmp) / "seq", cfg.character, cfg.frames, max(cfg.cameras), cfg.size,
                                         layout="even")  # evenly spaced subsets of an even ring are even rings
        seq = open_sequence(root)
        frames = seq.frames[: cfg.frames]
        _warm_up(seq, frames[0])
        cases = [(n, r) for n in cfg.cameras for r in cfg.resolutions]
        results = []
        for n, r in progress(cases, total=len(cases), description="bench recon"):
            row = {"cameras": n, "resolution": r}
            row.update(_speed_case(seq, subset(seq.names, n), frames, r, cfg.repeats))
            results.append(row)
            st = row["open3d_stages_ms"]
            info(f"{n} cameras, {r}^3: ours {row['ours_center_ms']:.1f} ms (centre) / {row['ours_corners_ms']:.1f} ms "
                 f"(corners), open3d {row['open3d_ms']:.0f} ms (dense {st['dense']:.0f} + carve {st['carve']:.0f} + "
                 f"readout {st['readout']:.0f}) -> x{row['speedup_corners']:.1f} end to end, "
                 f"x{row['speedup_corners_vs_carve_calls']:.1f} vs the carve calls; "
                 f"IoU {row['iou_corners_vs_open3d']:.4f}")
    doc = {"command": "studio bench recon " + " ".join(f"--{k} {v}" for k, v in
                                                        [("frames", cfg.frames), ("size", cfg.size)]),
           "sequence": str(cfg.seq) if cfg.seq else f"synthetic {cfg.character}, {max(cfg.cameras)}-camera ring",
           "image_size": list(seq.rig[seq.names[0]].image_size), "frames": len(frames), "results": results}
    return publish(cfg.out, doc, _speed_chart)


def _speed_chart(results, path):
    plt = pyplot()
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    for n in sorted({r["cameras"] for r in results}):
        rs = [r for r in results if r["cameras"] == n]
        x = [r["resolution"] for r in rs]
        line, = a.plot(x, [r["ours_corners_ms"] for r in rs], "o-", label=f"ours, {n} cams")
        a.plot(x, [r["open3d_ms"] for r in rs], "s--", color=line.get_color(), label=f"open3d, {n} cams")
        b.plot(x, [r["speedup_corners"] for r in rs], "o-", color=line.get_color(), label=f"{n} cams, end to end")
        b.plot(x, [r["speedup_corners_vs_carve_calls"] for r in rs], "s--", color=line.get_color(),
               label=f"{n} cams, vs carve calls only")
    a.set(xscale="log", yscale="log", xlabel="R (R^3-equivalent grid)", ylabel="ms per frame",
          title="carving, same rule as open3d (corners)")
    a.set_xticks(sorted({r["resolution"] for r in results}), [str(r) for r in sorted({r["resolution"] for r in results})])
    b.axhline(20, color="grey", lw=0.8, ls=":")
    b.set(xscale="log", xlabel="R", ylabel="speed-up over open3d (same rule)",
          title="speed-up (open3d end to end, or its carve calls only)")
    b.set_xticks(sorted({r["resolution"] for r in results}), [str(r) for r in sorted({r["resolution"] for r in results})])
    from matplotlib.ticker import NullFormatter

    for ax in (a, b):
        ax.xaxis.set_minor_formatter(NullFormatter())
    a.legend(fontsize=7)
    b.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)


def _accuracy_case(seq, lights, cfg) -> dict:
    """Score the hulls of all of ``seq``'s cameras over the sequence against its truth -> one summary row."""
    cams, floor = [seq.rig[n] for n in seq.names], seq.rig.floor_or_default()
    options = HullOptions(resolution=cfg.resolution, subvoxel=cfg.subvoxel)
    scores = []
    for f in progress(seq.valid_frames, total=len(seq.valid_frames), description=f"{len(cams)} cams"):
        tv, tf = seq.truth.mesh(f)
        scores.append(score_frame(cams, [seq.mask(n, f) for n in seq.names], floor, tv, tf, seq.truth.g(f),
                                  seq.truth.h(f), lights[f], options, cfg.texture_size))
    return summarize(scores)


def _accuracy_sequence(spec: str, n_cameras: int, ring_seed: int, cfg, tmp: Path):
    """The opened sequence of ``spec`` filmed by ring ``ring_seed`` of ``n_cameras``: reused from (or
    written to) --keep, else synthesised in ``tmp``."""
    name = f"{spec.replace(':', '_')}_{cfg.layout}{n_cameras}" + (f"_ring{ring_seed}" if ring_seed else "")
    folder = (cfg.keep or tmp) / name
    if not (cfg.keep and (folder / "calib.json").is_file()):
        synth_sequence(folder, spec, cfg.frames, n_cameras, cfg.size, cfg.layout, ring_seed)
    seq = open_sequence(folder)
    if seq.truth is None:
        raise InputError(f"{seq.root}: no truth/ folder; recon-accuracy needs a synthetic sequence")
    return seq


def _example_count(cameras: list[int]) -> int:
    """The camera count the example figure shows: 8 if measured, else the middle one."""
    return 8 if 8 in cameras else sorted(cameras)[len(cameras) // 2]


def _example_tiles(seq, lights, cfg, count: int = 4) -> tuple[list, float]:
    """Hull-vs-truth overlays (:func:`studio.bench.recon_accuracy.shadow_overlay`) of the first frame's first ``count``
    lights at twice the scoring texture size, and their mean IoU."""
    f = seq.valid_frames[0]
    cams, floor = [seq.rig[n] for n in seq.names], seq.rig.floor_or_default()
    r = reconstruct_frame(cams, [seq.mask(n, f) for n in seq.names], floor,
                          HullOptions(resolution=cfg.resolution, subvoxel=cfg.subvoxel))
    frame = CanonicalFrame(r.g, r.h, n=2 * cfg.texture_size, up=floor.normal)
    tv, tf = seq.truth.mesh(f)
    ls = lights[f][:count]
    return [shadow_overlay(r.mesh, tv, tf, frame, L) for L in ls], float(shadow_scores(r.mesh, tv, tf, frame, ls)[0].mean())


def _examples_figure(examples: dict, path: Path, n_cameras: int) -> None:
    """One row of overlays per character: where the hull's canonical shadow is right and wrong."""
    from matplotlib.patches import Patch

    plt = pyplot()
    rows, cols = len(examples), max(len(t) for t, _ in examples.values())
    fig, axes = plt.subplots(rows, cols, figsize=(2.2 * cols, 2.3 * rows + 0.4), squeeze=False)
    for i, (ch, (tiles, iou)) in enumerate(examples.items()):
        for j, ax in enumerate(axes[i]):
            ax.axis("off")
            if j < len(tiles):
                ax.imshow(tiles[j], interpolation="nearest")
        axes[i][0].set_title(f"{ch}: IoU {iou:.3f}", fontsize=8, loc="left")
    handles = [Patch(color=np.array(c) / 255, label=k) for k, c in OVERLAY_COLOURS.items()]
    handles[0].set_edgecolor("black")
    fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=8, frameon=False)
    fig.suptitle(f"hull vs true canonical shadow, {n_cameras} cameras, first frame, first lights", fontsize=9)
    fig.tight_layout(rect=(0, 0.05, 1, 0.97))
    save_figure(fig, path, dpi=110)


def _character_rows(ch: str, cfg, tmp: Path, examples: dict | None = None) -> list[dict]:
    """One row per camera count and ring seed for character spec ``ch``, all under the same lights.

    ``examples``: filled with ``ch`` -> the first ring's overlays (:func:`_example_tiles`) at
    :func:`_example_count` cameras."""
    rows, lights = [], None
    example_n = _example_count(cfg.cameras)
    for n in cfg.cameras:
        for ring_seed in cfg.ring_seeds:
            seq = _accuracy_sequence(ch, n, ring_seed, cfg, tmp)
            if lights is None:  # the same motion, so the same truth g: the same lights for every ring
                rng = np.random.default_rng(cfg.seed)
                floor = seq.rig.floor_or_default()
                lights = {f: appc_lights(rng, seq.truth.g(f), cfg.lights, floor=floor) for f in seq.frames}
            row = {"character": ch, "cameras": n, "ring_seed": ring_seed, **_accuracy_case(seq, lights, cfg)}
            rows.append(row)
            if examples is not None and n == example_n and ring_seed == cfg.ring_seeds[0]:
                examples[ch] = _example_tiles(seq, lights, cfg)
            info(f"{ch}, {n} cams, ring {ring_seed}: shadow IoU {row['shadow_iou_mean']:.4f} (worst frame "
                 f"{row['shadow_iou_frame_min']:.4f}; extra {row['shadow_extra_mean']:.3f}, missed "
                 f"{row['shadow_missed_mean']:.3f}), g {row['g_err_cm_mean']:.1f} cm (median "
                 f"{row['g_err_cm_median']:.1f}, max {row['g_err_cm_max']:.1f}), h {row['h_err_pct_mean']:.2f}%")
    return rows


SUMMARY_KEYS = ("shadow_iou_mean", "shadow_extra_mean", "shadow_missed_mean", "g_err_cm_mean", "h_err_pct_mean")


def summarize_rings(results: list[dict]) -> list[dict]:
    """Rows -> per (character, cameras): mean, std, min and max over the ring seeds of SUMMARY_KEYS."""
    out = []
    for key in dict.fromkeys((r["character"], r["cameras"]) for r in results):
        rs = [r for r in results if (r["character"], r["cameras"]) == key]
        row = {"character": key[0], "cameras": key[1], "rings": len(rs)}
        for k in SUMMARY_KEYS:
            v = np.array([r[k] for r in rs])
            row[k] = {"mean": float(v.mean()), "std": float(v.std()), "min": float(v.min()), "max": float(v.max())}
        out.append(row)
    return out


def run_bench_accuracy(cfg: BenchAccuracyConfig) -> dict:
    check_writable(cfg.out, cfg.force)
    examples: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        results = [row for ch in cfg.characters for row in _character_rows(ch, cfg, Path(tmp), examples)]
    example_path = cfg.out.with_name(cfg.out.stem + "_examples.png")
    _examples_figure(examples, example_path, _example_count(cfg.cameras))
    doc = {"command": "studio bench recon-accuracy " + " ".join(
               [f"--frames {cfg.frames}", f"--resolution {cfg.resolution}", f"--lights {cfg.lights}",
                f"--size {cfg.size}", f"--seed {cfg.seed}", "--characters " + " ".join(cfg.characters),
                "--cameras " + " ".join(map(str, cfg.cameras)), f"--layout {cfg.layout}",
                "--ring-seeds " + " ".join(map(str, cfg.ring_seeds)),
                "--subvoxel" if cfg.subvoxel else "--no-subvoxel"]),
           "layout": cfg.layout, "subvoxel": cfg.subvoxel,
           "lights": "paper App. C: 2-5 m from the hip horizontally, 1.75-3.5 m above the floor, uniform azimuth",
           "resolution": cfg.resolution, "texture_size": cfg.texture_size, "results": results,
           "summary_over_rings": summarize_rings(results)}
    return publish(cfg.out, doc, _accuracy_chart)


def _accuracy_chart(results, path):
    """IoU, g and h error against the camera count (mean over the rings, bars: min to max), and IoU by
    light elevation at 8 cameras."""
    plt = pyplot()
    summary = summarize_rings(results)
    fig, axes = plt.subplots(1, 4, figsize=(16, 3.8))
    keys = [("shadow_iou_mean", "hull vs true canonical shadow IoU", 0.95),
            ("g_err_cm_mean", "g error, mean (cm)", 3.0),
            ("h_err_pct_mean", "h error, mean (%)", 3.0)]
    for ax, (key, title, target) in zip(axes, keys):
        for ch in dict.fromkeys(r["character"] for r in summary):
            rs = [r for r in summary if r["character"] == ch]
            x = [r["cameras"] for r in rs]
            mean = np.array([r[key]["mean"] for r in rs])
            err = [mean - [r[key]["min"] for r in rs], np.array([r[key]["max"] for r in rs]) - mean]
            ax.errorbar(x, mean, yerr=err, fmt="o-", capsize=3, label=ch)
        ax.axhline(target, color="grey", ls=":", lw=0.8)
        ax.set(xlabel="cameras", title=title)
        ax.set_xticks(sorted({r["cameras"] for r in results}))
    axes[0].legend(fontsize=7)
    ax = axes[3]
    for ch in dict.fromkeys(r["character"] for r in results):
        rs = [r for r in results if r["character"] == ch and r["cameras"] == 8]
        if rs:
            bins = list(rs[0]["iou_by_light_elevation_deg"])
            ious = [np.nanmean([r["iou_by_light_elevation_deg"][b]["iou_mean"] or np.nan for r in rs]) for b in bins]
            ax.plot(bins, ious, "o-", label=ch)
    ax.axhline(0.95, color="grey", ls=":", lw=0.8)
    ax.set(xlabel="light elevation seen from O (deg)", title="IoU by light elevation, 8 cameras")
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
