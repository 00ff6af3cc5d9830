"""Plausibility checks: inputs that load but would give a meaningless run, each one line that says
what to do (a warning, or an InputError where nothing useful could come out).

- the subject's height outside :data:`calib.similarity.PLAUSIBLE_HEIGHT`: a unit error, with the
  unit that would fix it (:func:`check_height`);
- a light below the floor or inside the subject's bounding box (errors), nearer than
  :data:`LIGHT_CLEARANCE` to that box or almost straight above the subject (warnings); the
  monocular camera straight above it (:func:`check_lights`, :func:`check_camera`);
- masks that cover more than :data:`FULL_MASK` of their image, grouped over cameras and frames
  (:func:`full_masks`, :func:`warn_full_masks`).

The subject is measured once per run, on coarse hulls of up to :data:`SAMPLE_FRAMES` frames (the
first, middle and last; :func:`sample_subject`), before any stage writes a file. Each frame has two:
one that carves what a camera cannot see (no larger than the subject) for the lights and "too
tall", and one that keeps it (no smaller) for "too small", so that cameras that cut the subject do
not raise a false alarm. Every position
here is in the internal world (metres, Z up, floor z = 0; :mod:`studio.pipeline.scene`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from calib.errors import InputError
from calib.plane import Plane
from calib.similarity import PLAUSIBLE_HEIGHT, height_hint
from calib.virtual import CanonicalFrame
from recon.frame import HullOptions, carve_frame
from recon.subject import subject_root
from studio.console import warn
from studio.render.lights import LightSpec

LIGHT_CLEARANCE = 0.5  # metres between a light and the subject's bounding box
FULL_MASK = 0.9        # the fraction of its image a mask may cover
SAMPLE_FRAMES = 3      # frames whose coarse hulls measure the subject


@dataclass(frozen=True, eq=False)
class SubjectSample:
    """One frame's subject from two coarse hulls, internal world: the hull of what every camera sees
    (voxels outside an image carved: no larger than the subject where the cameras cut it) and the
    hull that keeps what a camera cannot see (no smaller).

    Attributes:
        frame: the frame index.
        lo, hi: (3,) float, the corners of the seen hull's bounding box.
        seen: the seen hull's g and h as a canonical frame (its centre O is the body centre).
        tallest: the height of the hull that keeps the unseen voxels (metres).
    """

    frame: int
    lo: np.ndarray
    hi: np.ndarray
    seen: CanonicalFrame
    tallest: float

    def distance(self, point) -> float:
        """Metres from ``point`` (3,) to the bounding box (0 inside it)."""
        p = np.asarray(point, float)
        return float(np.linalg.norm(np.maximum(0.0, np.maximum(self.lo - p, p - self.hi))))


def sample_frames(frames: list[int], n: int = SAMPLE_FRAMES) -> list[int]:
    """Up to ``n`` of ``frames``, spread evenly (the first, middle and last for 3)."""
    idx = np.linspace(0, len(frames) - 1, min(len(frames), n)).round().astype(int)
    return sorted({frames[i] for i in idx})


def sample_subject(seq, names: list[str], frames: list[int], resolution: int) -> list[SubjectSample]:
    """The subject in :func:`sample_frames` of ``frames``, from hulls of R = ``resolution`` of the
    cameras ``names``; a frame without both hulls is left out (the hull stage reports it).
    ``seq`` is in the internal world."""
    cams, floor, out = [seq.rig[n] for n in names], Plane.floor(), []
    for f in sample_frames(frames):
        masks = [seq.mask(n, f) for n in names]
        if not all(m.any() for m in masks):
            continue
        seen, kept = (_hull(cams, masks, HullOptions(resolution=resolution, outside=rule), f)
                      for rule in ("carve", "keep"))
        if seen is None or kept is None:
            continue
        pts, size = seen.points(), seen.grid.voxel_size
        g, h = subject_root(pts, floor, size)
        tallest = subject_root(kept.points(), floor, size)[1]
        out.append(SubjectSample(f, pts.min(axis=0) - size / 2, pts.max(axis=0) + size / 2,
                                 CanonicalFrame(g, max(h, size)), tallest))
    return out


def _hull(cams, masks, options: HullOptions, f: int):
    try:
        return carve_frame(cams, masks, options, Plane.floor(), where=f"frame {f}: ")[0]
    except InputError:
        return None


def check_height(samples: list[SubjectSample], units: str, fix: str) -> None:
    """Warn when the subject is surely too tall (the seen hulls' median height, no larger than the
    subject) or too small (the kept hulls', no smaller) to be a person: a unit error. The line says
    which unit would fix it, and ``fix`` what to do (formatted with ``unit``)."""
    if not samples:
        return
    seen = float(np.median([s.seen.h for s in samples]))
    tallest = float(np.median([s.tallest for s in samples]))
    h = seen if seen > PLAUSIBLE_HEIGHT[1] else tallest if tallest < PLAUSIBLE_HEIGHT[0] else None
    if h is not None:
        frames = ", ".join(str(s.frame) for s in samples)
        warn(height_hint(h, units, f"the subject (coarse hull of frame {frames})", fix,
                         "check the calibration's lengths (t) and the masks"))


def _named(spec: LightSpec, user) -> str:
    x, y, z = (float(v) for v in user.position)
    return f"light {spec.name!r} at ({x:g}, {y:g}, {z:g})"


def check_lights(lights: list[LightSpec], given: list[LightSpec], samples: list[SubjectSample]) -> None:
    """InputError for a light below the floor or inside the subject's box in a sampled frame; one
    warning for the lights nearer than LIGHT_CLEARANCE, one for those straight above the subject.

    ``lights`` are internal-world lights and ``given`` the same lights as the user gave them (their
    frame and unit, for the messages).
    """
    for s, user in zip(lights, given):
        if s.L[2] < 0:
            raise InputError(f"{_named(s, user)} is {-s.L[2]:.2f} m below the floor: it lights nothing the "
                             "cameras see; give it a position above the floor")
        inside = [smp.frame for smp in samples if smp.distance(s.L) == 0]
        if inside:
            raise InputError(f"{_named(s, user)} is inside the subject's bounding box (frame {inside[0]}): its "
                             f"shadow is undefined; place it at least {LIGHT_CLEARANCE:g} m from the subject")
    near = [(smp.distance(s.L), s.name, smp.frame) for s in lights for smp in samples
            if smp.distance(s.L) < LIGHT_CLEARANCE]
    if near:
        d, name, f = min(near)
        count = len({n for _, n, _ in near})
        warn(f"{count} light(s) nearer than {LIGHT_CLEARANCE:g} m to the subject (nearest: {name!r}, {d:.2f} m "
             f"from its bounding box in frame {f}): the shadow is huge and blurred; move the light further away")
    _warn_overhead([(s.name, s.L) for s in lights], samples, "light")


def check_camera(name: str, center, samples: list[SubjectSample]) -> None:
    """Warn when the monocular camera ``name`` at ``center`` (3,) world is almost straight above (or
    below) the subject's centre."""
    _warn_overhead([(name, np.asarray(center, float))], samples, "camera")


def _warn_overhead(eyes, samples: list[SubjectSample], kind: str) -> None:
    """One line for the eyes (name, (3,) world position) almost straight above or below the subject's
    centre in a sample (:meth:`calib.virtual.CanonicalFrame.overhead`)."""
    above = [(name, smp.frame) for name, eye in eyes for smp in samples if smp.seen.overhead(eye)]
    if above:
        names = sorted({n for n, _ in above})
        warn(f"{kind} {', '.join(repr(n) for n in names)} almost straight above or below the subject's centre "
             f"(frame {above[0][1]}): "
             f"its canonical texture has no clear up axis and falls back to a fixed world axis; "
             f"move the {kind} to the side")


def full_masks(names: list[str], masks, frame: int) -> dict[tuple[str, int], float]:
    """(camera, frame) -> the fraction of the image covered, for the masks ((H, W) bool each, of the
    cameras ``names``) that cover more than FULL_MASK of it."""
    cover = {(n, frame): float(np.mean(m)) for n, m in zip(names, masks)}
    return {k: v for k, v in cover.items() if v > FULL_MASK}


def warn_full_masks(found: dict[tuple[str, int], float]) -> None:
    """One line for every mask of ``found`` (:func:`full_masks`), with the count and the worst."""
    if not found:
        return
    (cam, f), worst = max(found.items(), key=lambda kv: (kv[1], -kv[0][1]))
    cams = sorted({c for c, _ in found})
    warn(f"{len(found)} mask(s) cover more than {FULL_MASK:.0%} of the image, in camera(s) {', '.join(cams[:6])}"
         f"{' ...' if len(cams) > 6 else ''} (worst: {cam} frame {f}, {worst:.0%}): such a view carves almost "
         "nothing; check that the subject is white on black there, or leave the camera out (--hull-cameras)")
