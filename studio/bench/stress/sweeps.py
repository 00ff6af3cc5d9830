"""The sweeps of ``studio stress``: what is perturbed, by how much, and which methods it touches.

A :class:`Sweep` is a list of :class:`Level`\\ s, each one input perturbed by a known amount
``x`` (the chart's horizontal axis). Mask and calibration levels perturb the sequence itself;
camera dropout keeps fewer hull cameras; the light sweeps move the light (all of them run in
one evaluation, one light per level); the pose and body sweeps film other synthetic characters
(:data:`BODIES`) with the same kind of camera ring. ``--quick`` keeps fewer levels.
"""

from __future__ import annotations

from dataclasses import dataclass

METHODS = ("hull", "cnn", "cnn_temporal", "baseline_a", "baseline_b")
MONOCULAR = ("cnn", "cnn_temporal", "baseline_a", "baseline_b")


@dataclass(frozen=True)
class Level:
    """One perturbed input.

    Attributes:
        x: the perturbation's size, on the sweep's axis (0: the clean input).
        label: e.g. ``"dilate 3 px"``.
        mask: ``(kind, amount)`` for :mod:`studio.bench.stress.perturb` (``erode_dilate``, ``holes``,
            ``ragged``, ``cut_limb``) applied to every camera's masks, or None.
        camera: ``(kind, amount)``: ``rotated`` (degrees), ``translated`` (metres), ``focal`` (factor).
        which: the cameras a calibration error hits: ``one`` (the monocular camera) or ``all``.
        n_cameras: hull cameras kept (camera dropout), or None for all.
        light: ``(kind, value)``: ``theta`` / ``elevation`` (degrees) or ``distance`` (metres).
        body: a key of :data:`BODIES` (another synthetic sequence), or None.
    """

    x: float
    label: str
    mask: tuple[str, float] | None = None
    camera: tuple[str, float] | None = None
    which: str = "all"
    n_cameras: int | None = None
    light: tuple[str, float] | None = None
    body: str | None = None


@dataclass(frozen=True)
class Sweep:
    """Attributes: name (``--sweeps``), title, xlabel, levels, methods (those the perturbation
    touches: the rest would only repeat the clean score), categorical (x is an index of labels)."""

    name: str
    title: str
    xlabel: str
    levels: list[Level]
    methods: tuple[str, ...] = METHODS
    categorical: bool = False


# name -> (character, motion, pose, proportions): bodies and poses outside the training set
BODIES = {
    "robot_dance": ("RobotExpressive", "Dance", None, None),
    "robot_running": ("RobotExpressive", "Running", None, None),
    "cesiumman": ("CesiumMan", None, None, None),
    "mh_long_limbs": ("makehuman:mh22", None, None, {"leg": (1.25, 1.0), "arm": (1.4, 1.0)}),
    "mh_heavy": ("makehuman:mh22", None, None, {"torso": (1.0, 1.9), "leg": (1.0, 1.8), "arm": (1.0, 1.8)}),
    **{f"mh_bend_{b}": ("makehuman:mh22", None, f"bend={b}", None) for b in (0, 30, 60, 90)},
    **{f"mh_arms_{a}": ("makehuman:mh22", None, f"arms={a}", None) for a in (60, 120, 170)},
}


def _mask_levels(kind: str, values, name: str, unit: str, sign: int = 1) -> list[Level]:
    """The clean level, then one per size in ``values`` (the perturbation's amount is ``sign * size``)."""
    return [Level(0.0, "clean")] + [Level(float(v), f"{name} {v:g} {unit}", mask=(kind, sign * v)) for v in values]


def _calib(kind: str, values, which: str, unit: str, scale=1.0) -> list[Level]:
    return [Level(0.0, "clean")] + [Level(float(v), f"{kind} {v:g} {unit} ({which})",
                                          camera=(kind, v * scale if kind != "focal" else 1 + v / 100), which=which)
                                    for v in values]


def all_sweeps(n_cameras: int, quick: bool) -> list[Sweep]:
    """Every sweep, for a sequence with ``n_cameras`` cameras; ``quick`` keeps fewer levels."""
    px = (1, 3, 5) if quick else (1, 2, 3, 4, 5)
    frac = (0.05, 0.15) if quick else (0.02, 0.05, 0.1, 0.15)
    rot = (0.5, 2.0) if quick else (0.25, 0.5, 1.0, 2.0)
    mm = (10, 50) if quick else (5, 10, 25, 50)
    focal = (-2, 2) if quick else (-2, -1, 1, 2)
    limb = (0.1, 0.2) if quick else (0.05, 0.1, 0.15, 0.2)
    counts = sorted({k for k in (16, 12, 8, 6, 5, 4, 3) if k <= n_cameras} | {n_cameras}, reverse=True)
    thetas = range(10, 180, 20) if quick else range(5, 180, 10)
    sweeps = [
        Sweep("erode", "Mask eroded", "erosion (px)", _mask_levels("erode_dilate", px, "erode", "px", -1)),
        Sweep("dilate", "Mask dilated", "dilation (px)", _mask_levels("erode_dilate", px, "dilate", "px")),
        Sweep("holes", "Holes in the masks", "area removed (%)",
              [Level(0.0, "clean")] + [Level(100 * f, f"holes {100 * f:g} %", mask=("holes", f)) for f in frac]),
        Sweep("ragged", "Ragged mask boundaries", "boundary noise (px)", _mask_levels("ragged", px, "ragged", "px")),
        Sweep("missed_limb", "A limb missed in every mask", "cut radius (% of height)",
              [Level(0.0, "clean")] + [Level(100 * f, f"limb cut {100 * f:g} %", mask=("cut_limb", f))
                                       for f in limb]),
    ]
    for which in ("one", "all"):
        sweeps += [
            Sweep(f"rotation_{which}", f"Camera rotation error ({which})", "rotation (deg)",
                  _calib("rotated", rot, which, "deg")),
            Sweep(f"translation_{which}", f"Camera position error ({which})", "translation (mm)",
                  _calib("translated", mm, which, "mm", scale=1e-3)),
            Sweep(f"focal_{which}", f"Focal length error ({which})", "focal length error (%)",
                  _calib("focal", focal, which, "%")),
        ]
    sweeps += [
        Sweep("dropout", "Cameras for the hull", "hull cameras",
              [Level(float(k), f"{k} cameras", n_cameras=k) for k in counts], methods=("hull",)),
        Sweep("theta", "Camera-light angle", "theta (deg)",
              [Level(float(t), f"theta {t} deg", light=("theta", t)) for t in thetas]),
        Sweep("elevation", "Light elevation", "elevation (deg)",
              [Level(float(e), f"elevation {e} deg", light=("elevation", e)) for e in (10, 25, 40, 60, 75)]),
        Sweep("distance", "Light distance", "distance (m)",
              [Level(float(d), f"distance {d:g} m", light=("distance", d)) for d in (1.5, 2.5, 4, 6, 10)]),
        Sweep("bend", "Bending forward (MakeHuman mh22)", "bend (deg)",
              [Level(float(b), f"bend {b} deg", body=f"mh_bend_{b}") for b in (0, 30, 60, 90)]),
        Sweep("arms", "Arms raised (MakeHuman mh22)", "arms raised (deg)",
              [Level(0.0, "arms down", body="mh_bend_0")]
              + [Level(float(a), f"arms {a} deg", body=f"mh_arms_{a}") for a in (60, 120, 170)]),
        Sweep("bodies", "Characters outside the training set", "character",
              [Level(float(i), name, body=name) for i, name in
               enumerate(("mh_bend_0", "cesiumman", "mh_long_limbs", "mh_heavy", "robot_running", "robot_dance"))],
              categorical=True),
    ]
    return sweeps


def choose(sweeps: list[Sweep], names: list[str] | None) -> list[Sweep]:
    """The sweeps called ``names`` (all when None); InputError naming an unknown one."""
    from calib.errors import InputError

    if not names:
        return sweeps
    known = {s.name: s for s in sweeps}
    groups = {"masks": ["erode", "dilate", "holes", "ragged", "missed_limb"],
              "calibration": [s.name for s in sweeps if s.name.startswith(("rotation", "translation", "focal"))],
              "light": ["theta", "elevation", "distance"], "poses": ["bend", "arms", "bodies"]}
    out = []
    for n in names:
        for m in groups.get(n, [n]):
            if m not in known:
                raise InputError(f"--sweeps: no sweep {n!r} (sweeps: {', '.join(known)}; groups: {', '.join(groups)})")
            if known[m] not in out:
                out.append(known[m])
    return out
