"""``studio recon SEQ_DIR --out DIR``: per-frame visual hull meshes, subject root and height, hull shadows.

Writes, into DIR::

    meshes/000000.ply ...           # the hull mesh per frame, world frame
    subject.json                    # floor (given or estimated), voxel size, per-frame g, h, timings;
                                    # frames skipped (an empty mask, or no hull) and why
    shadows/light00/000000.png ...  # the hull's canonical shadow per light (255 = occluder), if --lights
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Literal

import numpy as np

from calib.errors import InputError
from studio.cliargs import Command, arg

ESTIMATE_FRAMES = 30
COARSE = 48


@dataclass
class ReconConfig:
    seq_dir: Path = arg("the sequence folder", positional=True)
    out: Path = arg("output folder")
    cameras: Path | None = arg("calib.json (default: SEQ_DIR/calib.json)", default=None)
    use: list[str] | None = arg("only these cameras (default: all)", default=None)
    frames: list[int] | None = arg("only these frame indices (default: all)", default=None)
    resolution: int = arg("R for an R^3-equivalent voxel grid; 0 derives the voxel from the outputs", default=128)
    texture_size: int = arg("canonical shadow size N (texels per side)", default=128)
    pad: float = arg("canonical texture side / subject height", default=1.3)
    lights: list[float] | None = arg("point lights for hull shadows: x y z [x y z ...] (metres, world)", default=None)
    outside: Literal["keep", "carve"] = arg("voxels outside a camera's image: keep (that camera cannot tell) "
                                            "or carve", default="keep")
    sample: Literal["center", "corners"] = arg("voxel test: centre point, or conservative box (open3d's rule)",
                                               default="center")
    smooth: int = arg("Taubin smoothing iterations", default=10)
    subvoxel: bool = arg("place the surface inside the boundary voxels by the silhouettes' distances "
                         "(off: halfway between voxel centres)", default=True)
    decimate: bool = arg("decimate meshes to the triangle budget the outputs need", default=True)
    force: bool = arg("overwrite an existing output folder", default=False)


def _lights(values) -> np.ndarray:
    if not values:
        return np.zeros((0, 3))
    if len(values) % 3:
        raise InputError(f"--lights: needs x y z triples, got {len(values)} numbers")
    return np.asarray(values, float).reshape(-1, 3)


def _masks(seq, frame):
    """(list of (H, W) bool masks in camera order, names of the cameras whose mask is empty)."""
    masks = [seq.mask(n, frame) for n in seq.names]
    return masks, [n for n, m in zip(seq.names, masks) if not m.any()]


def _usable(seq, frames):
    """Yield (frame, masks) for the frames whose masks are all non-empty, in order."""
    for f in frames:
        masks, empty = _masks(seq, f)
        if not empty:
            yield f, masks


def _floor(seq, frames, options, cams):
    """The calib's floor, or one estimated from coarse hulls of up to 30 frames (printed)."""
    from recon.frame import carve_frame
    from recon.subject import estimate_floor, lowest_point
    from studio.console import info, progress

    rig = seq.rig
    if rig.floor is not None:
        return rig.floor, False, "floor from calib.json"
    pick = frames if len(frames) <= ESTIMATE_FRAMES else [frames[i] for i in
                                                           np.linspace(0, len(frames) - 1, ESTIMATE_FRAMES).astype(int)]
    coarse = replace(options, resolution=COARSE, voxel_size=0.0)
    lows = []
    for f, masks in progress(_usable(seq, pick), total=len(pick), description="estimating the floor"):
        try:
            hull, _ = carve_frame(cams, masks, coarse, None, where=f"frame {f}: ")
        except InputError:
            continue  # the main loop reports this frame
        lows.append(lowest_point(hull.points(), rig.up))
    est = estimate_floor(lows, cams, rig.up)
    info(est.how)
    return est.plane, True, est.how


def _resolution(seq, frames, cfg, options, cams, floor):
    """Voxel size (R^3-equivalent or derived from the outputs) and the output-driven triangle budget,
    from a coarse hull of the first frame that gives one."""
    from recon.frame import carve_frame
    from recon.resolution import choose_resolution
    from recon.subject import subject_root
    from studio.console import info

    hull, first_error = None, None
    for f in frames:
        try:
            hull, _ = carve_frame(cams, _masks(seq, f)[0], replace(options, resolution=COARSE, voxel_size=0.0),
                                  floor, where=f"frame {f}: ")
            break
        except InputError as e:
            first_error = first_error or str(e)
    if hull is None:
        raise InputError(f"{seq.root}: no frame gives a visual hull (first: {first_error})")
    g, h = subject_root(hull.points(), floor, hull.grid.voxel_size)
    res = choose_resolution(g + 0.5 * h * floor.normal, h, cfg.texture_size, cfg.pad, cams, cams)
    if cfg.resolution > 0:
        info(f"voxel grid: {cfg.resolution}^3-equivalent over each frame's bounds "
             f"(the outputs would need {res.voxel_size * 100:.2f} cm: {res.reason})")
        return options, res
    info(f"voxel grid derived from the outputs: {res.voxel_size * 100:.2f} cm ({res.reason})")
    return replace(options, voxel_size=res.voxel_size), res


def run_recon(cfg: ReconConfig) -> None:
    from calib.fileio import check_writable, write_image_atomic, write_json_atomic
    from calib.virtual import CanonicalFrame
    from recon.carve import outside_report
    from recon.frame import HullOptions, reconstruct_frame
    from recon.mesh import write_ply
    from recon.shadow import canonical_shadow
    from studio.console import info, progress, warn
    from studio.sequence import open_sequence

    lights = _lights(cfg.lights)
    out = check_writable(cfg.out, cfg.force)
    seq = open_sequence(cfg.seq_dir, cfg.cameras, cfg.use)
    frames = list(seq.frames if cfg.frames is None else cfg.frames)
    missing = sorted(set(frames) - set(seq.frames))
    if missing:
        raise InputError(f"{cfg.seq_dir}: no frame(s) {missing[:5]} (it has {seq.frames[0]}-{seq.frames[-1]})")
    cams = [seq.rig[n] for n in seq.names]
    options = HullOptions(cfg.resolution or 128, 0.0, cfg.outside, cfg.sample, cfg.smooth, 0, cfg.subvoxel)
    floor, estimated, floor_how = _floor(seq, frames, options, cams)
    options, res = _resolution(seq, frames, cfg, options, cams, floor)
    records, skipped, outside = [], [], {n: 0.0 for n in seq.names}
    for f in progress(frames, total=len(frames), description="visual hulls"):
        masks, empty = _masks(seq, f)
        if empty:
            warn(f"frame {f}: the mask is empty in camera(s) {', '.join(empty)}; frame skipped")
            skipped.append({"frame": f, "why": f"empty mask: {', '.join(empty)}"})
            continue
        try:
            r = reconstruct_frame(cams, masks, floor, options, where=f"frame {f}: ")
        except InputError as e:
            warn(f"{e}; frame skipped")
            skipped.append({"frame": f, "why": str(e)})
            continue
        mesh = r.mesh
        if cfg.decimate:
            from recon.mesh import decimate
            mesh = decimate(mesh, res.triangle_budget(mesh.area()))
        write_ply(out / "meshes" / f"{f:06d}.ply", mesh)
        frame = CanonicalFrame(r.g, r.h, n=cfg.texture_size, pad=cfg.pad, up=floor.normal)
        for k, L in enumerate(lights):
            shadow = canonical_shadow(mesh.vertices, mesh.faces, frame, L)
            write_image_atomic(out / "shadows" / f"light{k:02d}" / f"{f:06d}.png", shadow.astype(np.uint8) * 255)
        for name, frac in outside_report(r.hull, cams).items():
            outside[name] = max(outside[name], frac)
        records.append({"frame": f, "g": [round(float(x), 6) for x in r.g], "h": round(r.h, 6),
                        "voxel_size": r.hull.grid.voxel_size, "n_voxels": r.hull.n_voxels,
                        "pieces_kept": int(sum(r.pieces.kept)), "voxels_dropped": r.pieces.dropped_voxels,
                        "triangles": mesh.n_faces, "ms": {k: round(v, 2) for k, v in r.ms.items()}})
    for name, frac in outside.items():
        if frac > 0:
            what = "kept there (that camera cannot tell)" if cfg.outside == "keep" else "carved there"
            warn(f"camera {name!r}: up to {100 * frac:.1f}% of the hull lies outside its image; {what}")
    write_json_atomic(out / "subject.json", {
        "floor": floor.to_dict(), "floor_estimated": estimated, "floor_how": floor_how,
        "up": [float(x) for x in floor.normal], "outside_policy": cfg.outside, "sample": cfg.sample,
        "outside_fraction": outside, "texture_size": cfg.texture_size, "pad": cfg.pad,
        "lights": lights.tolist(), "resolution": {"requested": cfg.resolution, "outputs_need_m": res.voxel_size,
                                                  "why": res.reason}, "frames": records, "skipped": skipped})
    if not records:
        raise InputError(f"{cfg.seq_dir}: no frame gave a visual hull ({len(skipped)} skipped; "
                         f"first: frame {skipped[0]['frame']}: {skipped[0]['why']}); see {out / 'subject.json'}")
    ms = np.mean([r["ms"]["carve"] for r in records])
    note = f", {len(skipped)} frame(s) skipped (listed in subject.json)" if skipped else ""
    info(f"wrote {len(records)} hull(s) to {out} (carving {ms:.1f} ms/frame on average){note}")


COMMANDS = [Command(("recon",), ReconConfig, run_recon,
                    help="visual hull per frame: PLY meshes, subject root and height, hull canonical shadows")]
