"""Profile the hull (recon) stage per frame, piece by piece, as ``studio recon`` / ``studio process`` run it.

    python scripts/profile_hull.py SEQ_DIR [--lights x y z ...] [--resolution 128] [--texture-size 128]
                                   [--repeat 2] [--frames 0 1 2] [--cpu]

Prints a table: piece, ms per frame (the fastest of ``--repeat`` passes, and the first pass: what one
run pays, with lazy imports and first calls), then the one-off pieces (the floor estimate, the
resolution probe, the imports) in ms and spread per frame, and the heavy modules the stage loaded. It uses only
public functions of ``recon/`` and ``studio.sequence`` and mirrors the steps of the recon stage:

    masks -> [floor: coarse hulls, once] -> [resolution probe: one coarse hull, once]
    per frame: bounds, carve, pieces, silhouette distances, marching cubes, Taubin, g and h,
               decimation, PLY write, canonical shadow per light, outside report.

Example (the demo's sizes)::

    studio synth sequence /tmp/prof/seq --frames 6 --cameras 8 --size 320x240 --rgb-cameras none
    nice python scripts/profile_hull.py /tmp/prof/seq --lights 2 2 2.6
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections import defaultdict
from dataclasses import replace
from pathlib import Path

T_START = time.perf_counter()


HEAVY = ("scipy.ndimage", "scipy.optimize", "scipy.sparse", "cv2", "skimage.measure", "numba", "trimesh",
         "open3d", "fast_simplification")


def _imports() -> dict[str, float]:
    """Milliseconds to import the modules every run of the stage needs (first import in this process)."""
    out = {}
    for name in ("numpy", "cv2", "scipy.ndimage", "recon.frame", "recon.shadow", "recon.mesh", "studio.sequence"):
        t = time.perf_counter()
        __import__(name)
        out[name] = 1e3 * (time.perf_counter() - t)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("seq_dir", type=Path)
    ap.add_argument("--lights", type=float, nargs="*", default=[2.0, 2.0, 2.6])
    ap.add_argument("--resolution", type=int, default=128)
    ap.add_argument("--texture-size", type=int, default=128)
    ap.add_argument("--pad", type=float, default=1.3)
    ap.add_argument("--repeat", type=int, default=2, help="passes over the frames (the fastest is shown: the machine may be shared)")
    ap.add_argument("--frames", type=int, nargs="*", default=None)
    ap.add_argument("--cpu", action="store_true",
                    help="per-frame pieces in CPU seconds of this process (steadier on a shared machine; "
                         "counts every thread's time)")
    a = ap.parse_args(argv)
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    imports = _imports()

    import numpy as np

    from calib.virtual import CanonicalFrame
    from recon.carve import outside_report
    from recon.components import supported_pieces
    from recon.frame import HullOptions, carve_frame, hull_root
    from recon.mesh import crop, decimate, marching_cubes, taubin, write_ply
    from recon.resolution import choose_resolution
    from recon.shadow import canonical_shadow
    from recon.subject import estimate_floor, lowest_point, subject_root
    from recon.surface import SilhouetteDistance
    from studio.sequence import open_sequence

    lights = np.asarray(a.lights, float).reshape(-1, 3)
    once: dict[str, float] = {}
    t = time.perf_counter()
    seq = open_sequence(a.seq_dir)
    frames = list(seq.frames if a.frames is None else a.frames)
    cams = [seq.rig[n] for n in seq.names]
    once["open sequence"] = 1e3 * (time.perf_counter() - t)
    options = HullOptions(a.resolution, 0.0, "keep", "center", 10, 0, True)
    coarse = replace(options, resolution=48, voxel_size=0.0)

    t = time.perf_counter()
    masks0 = {f: [seq.mask(n, f) for n in seq.names] for f in frames[:30]}
    floor = seq.rig.floor
    if floor is None:
        lows = [lowest_point(carve_frame(cams, masks0[f], coarse)[0].points(), seq.rig.up) for f in masks0]
        floor = estimate_floor(lows, cams, seq.rig.up).plane
        once["floor estimate (coarse hulls)"] = 1e3 * (time.perf_counter() - t)
    else:
        once["floor estimate (given: none)"] = 0.0
    t = time.perf_counter()
    hull0, _ = carve_frame(cams, masks0[frames[0]], coarse, floor)
    g0, h0 = subject_root(hull0.points(), floor, hull0.grid.voxel_size)
    res = choose_resolution(g0 + 0.5 * h0 * floor.normal, h0, a.texture_size, a.pad, cams, cams)
    once["resolution probe (coarse hull)"] = 1e3 * (time.perf_counter() - t)

    clock = time.process_time if a.cpu else time.perf_counter
    runs: dict[str, list[float]] = defaultdict(list)
    out = Path(tempfile.mkdtemp(prefix="profile_hull_"))
    first_pass = {}
    for rep in range(a.repeat):
        per: dict[str, float] = defaultdict(float)
        for f in frames:
            tick = [clock()]

            def lap(name):
                now = clock()
                per[name] += 1e3 * (now - tick[0])
                tick[0] = now

            masks = [seq.mask(n, f) for n in seq.names]
            lap("masks")
            hull, _ = carve_frame(cams, masks, options, floor)
            lap("bounds + carve")
            pieces = supported_pieces(hull.occupancy, hull.grid, cams)
            lap("pieces")
            distance = SilhouetteDistance(cams, masks, True)
            lap("silhouette distances")
            occ, sub = crop(pieces.occupancy, hull.grid)
            mesh = marching_cubes(occ, sub, distance)
            lap("surface field + marching cubes")
            mesh = taubin(mesh, options.smooth)
            lap("taubin")
            g, h = hull_root(cams, masks, floor, pieces, hull.grid, mesh, "keep")
            lap("g, h (hull_root)")
            n_before = mesh.n_faces
            mesh = decimate(mesh, res.triangle_budget(mesh.area()))
            lap("decimate")
            write_ply(out / f"{f:06d}.ply", mesh)
            lap("write PLY")
            frame = CanonicalFrame(g, h, n=a.texture_size, pad=a.pad, up=floor.normal)
            for L in lights:
                canonical_shadow(mesh.vertices, mesh.faces, frame, L)
            lap("canonical shadows")
            outside_report(hull, cams)
            lap("outside report")
            if rep == 0:
                print(f"frame {f}: {hull.n_voxels} voxels, {n_before} -> {mesh.n_faces} triangles, "
                      f"g {np.round(g, 4).tolist()}, h {h:.4f}", flush=True)
        for k, v in per.items():
            runs[k].append(v / len(frames))
        if rep == 0:
            first_pass = dict(per)
    n = len(frames)
    width = max(len(k) for k in list(runs) + list(once) + ["per-frame total (1st pass)"]) + 2
    print(f"\n{'piece':<{width}}{'ms/frame':>10}{'1st pass':>10}")
    total = 0.0
    for k, v in runs.items():
        m = float(np.min(v))
        total += m
        print(f"{k:<{width}}{m:>10.1f}{first_pass[k] / n:>10.1f}")
    print(f"{'per-frame total (warm)':<{width}}{total:>10.1f}")
    cold = sum(first_pass.values()) / n
    print(f"{'per-frame total (1st pass)':<{width}}{cold:>10.1f}   (with lazy imports and first calls)")
    print(f"\n{'one-off piece':<{width}}{'ms':>10}{'ms/frame':>10}")
    once_total = 0.0
    for k, v in once.items():
        once_total += v
        print(f"{k:<{width}}{v:>10.1f}{v / n:>10.1f}")
    up_front = sum(imports.values())
    print(f"{'imports up front':<{width}}{up_front:>10.1f}{up_front / n:>10.1f}   (numpy, cv2, scipy.ndimage, recon)")
    print(f"\none run of the stage: {cold + once_total / n:.1f} ms/frame over {n} frames, {len(lights)} light(s) "
          f"(1st pass + one-offs); {cold + (once_total + up_front) / n:.1f} with the imports up front")
    print("\nimports up front (ms): " + ", ".join(f"{k} {v:.0f}" for k, v in imports.items()))
    print("heavy modules loaded by the end: " + ", ".join(m for m in HEAVY if m in sys.modules))
    return 0


if __name__ == "__main__":
    sys.exit(main())
