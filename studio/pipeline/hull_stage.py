"""The hull stage: the multi-camera visual hull per frame, the ground-truth baseline.

:func:`plan_hull` chooses the voxel size once per sequence (from a coarse hull of the
first frame, and what the outputs need); :func:`hull_frame` turns one frame's masks into
a :class:`HullFrame` in memory: the mesh, g, h, the hull's own canonical frame and its
canonical shadow per light. :func:`run_hull_stage` maps it over the scene's frames and
writes the outputs (never the way the next stage gets its input)::

    meshes/000000.ply ...           # the hull mesh per frame, in the calibration's frame and unit
    subject.json                    # floor, voxel size and why, per-frame g (calibration frame), h (m), timings,
                                    # frames skipped and why
    shadows/<light>/000000.png ...  # the hull's canonical shadow per light (255 = occluder), on its own plane

With a :class:`studio.pipeline.resume.FrameCache` (``studio process``), a frame whose inputs are
those of an earlier run's record (:func:`frame_digest`) is not carved again, and the returned
frames hold no mesh in memory: :func:`hull_mesh` reads it back from ``meshes/`` when needed,
so a run's memory does not grow with its meshes, and a reused frame and a computed one give
the later stages the very same mesh.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Literal

import numpy as np

from calib.errors import InputError
from calib.fileio import write_image_atomic, write_json_atomic
from calib.similarity import Similarity
from calib.virtual import DEFAULT_PAD, CanonicalFrame
from recon.carve import outside_report
from recon.diagnose import hull_coverage, sees_whole, silhouette_directions
from recon.frame import HullOptions, carve_frame, reconstruct_frame
from recon.mesh import Mesh, decimate, read_ply, write_ply
from recon.resolution import DECIMATION_SLACK, Resolution, choose_resolution
from recon.shadow import canonical_shadow
from recon.subject import subject_root
from studio.console import info, progress, warn
from studio.pipeline.pool import FramePool
from studio.pipeline.plausible import full_masks, warn_full_masks
from studio.pipeline.resume import STAGE_CODE, Digest, FrameCache, code_digest
from studio.pipeline.scene import COARSE, Scene


@dataclass(frozen=True)
class HullConfig:
    """Attributes:
        resolution: R for an R^3-equivalent voxel grid over each frame's bounds; 0 derives
            the voxel from the outputs (:mod:`recon.resolution`).
        texture_size: canonical shadow size N; pad: texture side / subject height.
        outside: voxels outside a camera's image: "keep" (that camera cannot tell) or "carve".
        sample: voxel test, "center" or "corners" (:mod:`recon.carve`).
        smooth: Taubin iterations; subvoxel: sub-voxel surface (:mod:`recon.surface`).
        decimate: decimate meshes to the triangle budget the outputs need.
        decimation_slack: decimate only meshes over this many times their budget (2: the
            decimation would cost more than the extra triangles; 1 where the fast renderer's
            ray caster uses them, whose BVH costs about 0.7 us a triangle per frame).
    """

    resolution: int = 128
    texture_size: int = 128
    pad: float = DEFAULT_PAD
    outside: Literal["keep", "carve"] = "keep"
    sample: Literal["center", "corners"] = "center"
    smooth: int = 10
    subvoxel: bool = True
    decimate: bool = True
    decimation_slack: float = DECIMATION_SLACK

    def options(self) -> HullOptions:
        return HullOptions(self.resolution or 128, 0.0, self.outside, self.sample, self.smooth, 0, self.subvoxel)


@dataclass(frozen=True)
class HullPlan:
    """The per-sequence choices: the carving options (voxel size set) and the output-driven resolution."""

    options: HullOptions
    resolution: Resolution
    config: HullConfig


@dataclass(eq=False)
class HullFrame:
    """One frame's hull, internal world.

    Attributes:
        frame: the frame index.
        mesh: the hull mesh (decimated to the budget when asked), or None once it is written:
            :func:`hull_mesh` reads it back from ``mesh_file``.
        g: (3,) float, the floor contact point; h: the height in metres.
        canonical: the hull's own canonical frame (its g and h).
        shadows: (K, N, N) bool, the hull's canonical shadow per scene light on ``canonical``.
        record: the frame's line of subject.json (voxels, pieces, triangles, ms per step).
        outside: camera name -> fraction of the hull outside its image.
        full: (camera, frame) -> fraction of the image its mask covers, where more than
            :data:`studio.pipeline.plausible.FULL_MASK`.
        mesh_file: the written PLY (calibration frame and unit), or None.
        digest: the digest of the frame's inputs (:func:`frame_digest`), or "".
    """

    frame: int
    mesh: Mesh | None
    g: np.ndarray
    h: float
    canonical: CanonicalFrame
    shadows: np.ndarray
    record: dict
    outside: dict[str, float] = field(default_factory=dict)
    full: dict[tuple[str, int], float] = field(default_factory=dict)
    mesh_file: Path | None = None
    digest: str = ""


@dataclass(frozen=True)
class MeshFile:
    """A hull mesh in a PLY (calibration frame and unit); calling it reads it:
    ((V, 3) float, internal world; (F, 3) int). Small, so it travels to cluster workers."""

    path: Path
    to_world: Similarity

    def __call__(self) -> tuple[np.ndarray, np.ndarray]:
        mesh = read_ply(self.path)
        v = mesh.vertices if self.to_world.is_identity else self.to_world.points(mesh.vertices)
        return v, mesh.faces


def hull_mesh(scene: Scene, hf: HullFrame) -> Mesh:
    """``hf``'s mesh, internal world: in memory, or read back from its PLY."""
    return hf.mesh if hf.mesh is not None else Mesh(*MeshFile(hf.mesh_file, scene.to_world)())


@dataclass(eq=False)
class HullResult:
    """The stage's output: frame -> :class:`HullFrame`, the frames skipped (and why), the plan."""

    frames: dict[int, HullFrame]
    skipped: list[dict]
    plan: HullPlan


def _masks(scene: Scene, f: int) -> tuple[list[np.ndarray], list[str]]:
    """((H, W) bool masks of the hull cameras, names of those whose mask is empty)."""
    masks = [scene.seq.mask(n, f) for n in scene.hull_cameras]
    return masks, [n for n, m in zip(scene.hull_cameras, masks) if not m.any()]


def plan_hull(scene: Scene, cfg: HullConfig) -> HullPlan:
    """The voxel size (R^3-equivalent, or derived from the outputs) and the triangle budget,
    from a coarse hull of the first frame that gives one (said on the console)."""
    cams, coarse = scene.hull_cams(), replace(cfg.options(), resolution=COARSE, voxel_size=0.0)
    hull, first_error = None, None
    for f in scene.frames:
        masks, empty = _masks(scene, f)
        if empty:
            first_error = first_error or f"frame {f}: the mask is empty in camera(s) {', '.join(empty)}"
            continue
        try:
            hull, _ = carve_frame(cams, masks, coarse, scene.floor, where=f"frame {f}: ")
            break
        except InputError as e:
            first_error = first_error or str(e)
    if hull is None:
        raise InputError(f"{scene.seq.root}: no frame gives a visual hull (first: {first_error})")
    g, h = subject_root(hull.points(), scene.floor, hull.grid.voxel_size)
    res = choose_resolution(g + 0.5 * h * scene.up, h, cfg.texture_size, cfg.pad, cams, cams)
    options = cfg.options()
    if cfg.resolution > 0:
        info(f"voxel grid: {cfg.resolution}^3-equivalent over each frame's bounds "
             f"(the outputs would need {res.voxel_size * 100:.2f} cm: {res.reason})")
    else:
        info(f"voxel grid derived from the outputs: {res.voxel_size * 100:.2f} cm ({res.reason})")
        options = replace(options, voxel_size=res.voxel_size)
    return HullPlan(options, res, cfg)


def hull_frame(scene: Scene, plan: HullPlan, f: int, masks) -> HullFrame:
    """One frame's :class:`HullFrame` from the hull cameras' ``masks`` (list of (H, W) bool), with the
    cameras' diagnostics in its record (:func:`camera_diagnostics`)."""
    t0 = time.perf_counter()
    r = reconstruct_frame(scene.hull_cams(), masks, scene.floor, plan.options, where=f"frame {f}: ")
    hf = finish_frame(scene, plan, f, r, t0)
    hf.record.update(camera_diagnostics(scene, hf, masks))
    return hf


def camera_diagnostics(scene: Scene, hf: HullFrame, masks) -> dict:
    """``coverage`` (camera -> the fraction of its mask the hull covers), ``seeing`` (the cameras whose
    mask holds the whole subject) and ``directions`` (the distinct silhouette directions among those),
    for the failure flags (:mod:`studio.pipeline.flags`)."""
    cams = scene.hull_cams()
    cover = hull_coverage(hf.mesh.vertices, hf.mesh.faces, cams, masks)
    seeing = [c for c, m in zip(cams, masks) if sees_whole(m)]
    return {"coverage": {n: round(v, 4) for n, v in cover.items()}, "seeing": len(seeing),
            "directions": silhouette_directions(seeing, hf.g + 0.5 * hf.h * scene.up, scene.up)}


def finish_frame(scene: Scene, plan: HullPlan, f: int, r, t0: float) -> HullFrame:
    """The rest of :func:`hull_frame` after carving and meshing (``r``: a :class:`recon.frame.FrameHull`,
    started at ``t0``): decimation, the canonical shadows, the frame's record."""
    cams, cfg = scene.hull_cams(), plan.config
    t1 = time.perf_counter()
    budget = plan.resolution.triangle_budget(r.mesh.area())
    mesh = decimate(r.mesh, budget, cfg.decimation_slack) if cfg.decimate else r.mesh
    mesh = Mesh(mesh.vertices.astype(np.float32).astype(float), mesh.faces)  # exactly the PLY's vertices
    frame = CanonicalFrame(r.g, r.h, n=cfg.texture_size, pad=cfg.pad, up=scene.up)
    t2 = time.perf_counter()
    shadows = np.array([canonical_shadow(mesh.vertices, mesh.faces, frame, L) for L in scene.light_positions],
                       bool).reshape(-1, cfg.texture_size, cfg.texture_size)
    t3 = time.perf_counter()
    ms = {**{k: round(v, 2) for k, v in r.ms.items()}, "decimate": round(1e3 * (t2 - t1), 2),
          "shadows": round(1e3 * (t3 - t2), 2), "total": round(1e3 * (t3 - t0), 2)}
    record = {"frame": f, "g": [round(float(x), 6) for x in scene.to_user(r.g)], "h": round(r.h, 6),
              "voxel_size": r.hull.grid.voxel_size, "n_voxels": r.hull.n_voxels,
              "pieces_kept": int(sum(r.pieces.kept)), "voxels_dropped": r.pieces.dropped_voxels,
              "triangles": mesh.n_faces, "ms": ms}
    outside = dict(zip(scene.hull_cameras, outside_report(r.hull, cams, max_points=5000).values()))
    return HullFrame(f, mesh, r.g, r.h, frame, shadows, record, outside)


def run_hull_stage(scene: Scene, cfg: HullConfig, out: Path | None = None, workers: int | FramePool = 0,
                   cache: FrameCache | None = None) -> HullResult:
    """Every frame's hull (skipping, and listing, frames with an empty mask or no hull); writes ``out``.

    The frames run in ``workers`` processes (0: one per CPU core), or on a :class:`FramePool`'s
    cluster (:mod:`studio.pipeline.parallel`). With ``cache`` (and ``out``), frames recorded with
    the same inputs are reused, and the frames keep no mesh in memory (module docstring).
    """
    pool = workers if isinstance(workers, FramePool) else FramePool(workers)
    cached = cache is not None and out is not None
    plan = plan_hull(scene, cfg)
    frames, skipped, todo, digests = {}, [], [], {}
    for f in progress(scene.frames, total=len(scene.frames), description="digests of the frames' inputs") \
            if cached else scene.frames:
        got = None
        if cached:
            digests[f] = frame_digest(scene, plan, f)
            got = cache.get(f, digests[f])
        if got is None:
            todo.append(f)
        else:
            _keep(frames, skipped, f, got, out)
    forks = scene.seq.forks_safely(scene.hull_cameras)
    if todo and (n := pool.size(len(todo), forks)) > 1:
        info(f"visual hulls: {n} {'worker processes' if pool.client is None else 'cluster workers'}")
    elif todo and not forks and pool.client is None and pool.size(len(todo)) > 1:
        info("visual hulls: one process (masks from videos cannot be decoded in forked workers; "
             "--scheduler local runs them in parallel)")
    done = pool.map(_frame_or_skip, todo, (scene, plan, out, not cached), forks) if todo else iter(())
    for f, got in progress(done, total=len(todo), description="visual hulls") if todo else ():
        if cached:
            got = _recorded(cache, out, f, digests[f], got, scene.light_names)
        _keep(frames, skipped, f, got, out)
    result = HullResult(dict(sorted(frames.items())), sorted(skipped, key=lambda s: s["frame"]), plan)
    _warn_skipped(result.skipped)
    _warn_outside(result, scene.hull_cameras, cfg.outside)
    warn_full_masks({k: v for hf in result.frames.values() for k, v in hf.full.items()})
    if out is not None:
        write_json_atomic(out / "subject.json", subject_summary(scene, result), force=True)
    if not frames:
        first = skipped[0] if skipped else {"frame": "-", "why": "no frames"}
        raise InputError(f"{scene.seq.root}: no frame gave a visual hull ({len(skipped)} skipped; "
                         f"first: frame {first['frame']}: {first['why']})")
    ms = np.mean([h.record["ms"]["carve"] for h in frames.values()])
    note = f", {len(skipped)} frame(s) skipped (listed in subject.json)" if skipped else ""
    info(f"{len(frames)} hull(s) (carving {ms:.1f} ms/frame on average){note}")
    return result


def _keep(frames: dict, skipped: list, f: int, got: HullFrame | str, out: Path | None) -> None:
    if isinstance(got, HullFrame):
        if got.mesh is None:
            got.mesh_file = _mesh_path(out, f)  # wherever the output folder is now
        frames[f] = got
    else:
        skipped.append({"frame": f, "why": got})


def _recorded(cache: FrameCache, out: Path, f: int, digest: str, got: HullFrame | str, lights: list[str]):
    """Record a computed frame (without its mesh, which is in its PLY) and return what the run keeps."""
    if isinstance(got, HullFrame):
        got.mesh, got.digest = None, digest
        files = [_mesh_path(out, f)] + [out / "shadows" / n / f"{f:06d}.png" for n in lights]
    else:
        files = []
    cache.put(f, digest, got, files)
    return got


def frame_digest(scene: Scene, plan: HullPlan, f: int) -> str:
    """The digest of everything frame ``f``'s hull and its outputs depend on (:mod:`studio.pipeline.resume`)."""
    masks, _ = _masks(scene, f)
    return Digest().add(code_digest(*STAGE_CODE["recon"]), plan.options, plan.resolution, plan.config,
                        scene.hull_cams(), scene.floor, scene.up, scene.to_world, scene.light_names,
                        scene.light_positions, masks).hex()


def _mesh_path(out: Path, f: int) -> Path:
    return out / "meshes" / f"{f:06d}.ply"


def _frame_or_skip(f: int, scene: Scene, plan: HullPlan, out: Path | None, keep_mesh: bool = True) -> HullFrame | str:
    """Frame ``f``'s :class:`HullFrame`, written to ``out`` (without its mesh unless ``keep_mesh``: it is
    in its PLY); or why it is skipped (an empty mask, no hull)."""
    masks, empty = _masks(scene, f)
    if empty:
        return f"the mask is empty in camera(s) {', '.join(empty)}"
    try:
        hf = hull_frame(scene, plan, f, masks)
    except InputError as e:
        return str(e).removeprefix(f"frame {f}: ")
    hf.full = full_masks(scene.hull_cameras, masks, f)
    if out is not None:
        _write_frame(scene, out, hf)
        if not keep_mesh:
            hf.mesh = None
    return hf


def _write_frame(scene: Scene, out: Path, hf: HullFrame) -> None:
    """The frame's mesh (calibration frame and unit) and canonical shadows (255 = occluder)."""
    mesh = hf.mesh
    if not scene.to_world.is_identity:
        mesh = Mesh(scene.to_user(mesh.vertices), mesh.faces)
    write_ply(_mesh_path(out, hf.frame), mesh)
    for name, shadow in zip(scene.light_names, hf.shadows):
        write_image_atomic(out / "shadows" / name / f"{hf.frame:06d}.png", shadow.astype(np.uint8) * 255, force=True)


def worst_outside(result: HullResult, names: list[str]) -> dict[str, float]:
    """camera name -> the largest fraction of a frame's hull outside its image, over the frames."""
    return {n: max((hf.outside.get(n, 0.0) for hf in result.frames.values()), default=0.0) for n in names}


def _warn_skipped(skipped: list[dict]) -> None:
    """One line for the frames that gave no hull: how many, and the first with its reason."""
    if skipped:
        first, frames = skipped[0], [s["frame"] for s in skipped]
        listed = ", ".join(map(str, frames[:10])) + (" ..." if len(frames) > 10 else "")
        warn(f"{len(skipped)} frame(s) skipped, no hull (listed in subject.json): frame {first['frame']}: "
             f"{first['why']}" + (f" (frames {listed})" if len(skipped) > 1 else ""))


def _warn_outside(result: HullResult, names: list[str], policy: str) -> None:
    """One line for the cameras whose image the hull leaves: how many, and the worst two."""
    bad = sorted(((f, n) for n, f in worst_outside(result, names).items() if f > 0), reverse=True)
    if bad:
        what = "kept there (that camera cannot tell)" if policy == "keep" else "carved there"
        listed = ", ".join(f"{n} {100 * f:.1f}%" for f, n in bad[:2]) + (", ..." if len(bad) > 2 else "")
        warn(f"part of the hull lies outside the image of {len(bad)} camera(s) (worst: {listed}; all in "
             f"subject.json 'outside_fraction'); {what}")


def subject_summary(scene: Scene, result: HullResult) -> dict:
    """subject.json: the floor and voxel choices, per-frame g (calibration frame), h (metres), timings."""
    cfg, res = result.plan.config, result.plan.resolution
    worst = worst_outside(result, scene.hull_cameras)
    back = scene.to_world.inverse()
    return {"floor": back.plane(scene.floor).to_dict(), "floor_estimated": scene.floor_estimated,
            "floor_how": scene.floor_how, "up": [float(x) for x in back.directions(scene.up)],
            "units": scene.units, "world_from_user": scene.to_world.to_dict(), "cameras": scene.hull_cameras,
            "outside_policy": cfg.outside, "sample": cfg.sample, "outside_fraction": worst,
            "texture_size": cfg.texture_size, "pad": cfg.pad, "lights": scene.light_names,
            "resolution": {"requested": cfg.resolution, "outputs_need_m": res.voxel_size, "why": res.reason},
            "frames": [hf.record for hf in result.frames.values()], "skipped": skipped_frames(scene, result.skipped)}


def skipped_frames(scene: Scene, hull_skipped: list[dict]) -> list[dict]:
    """``[{"frame", "why"}]``, by frame: the frames the scene left out (an empty monocular mask) and
    those the hull stage skipped (``hull_skipped``): what the outputs' ``skipped`` lists."""
    before = [{"frame": f, "why": why} for f, why in scene.skipped.items()]
    return sorted(before + list(hull_skipped), key=lambda s: s["frame"])
