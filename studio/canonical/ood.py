"""Is the CNN's input like its training data? Three per-frame tests, as pure functions.

``studio process`` uses them to flag frames where the CNN is likely wrong:

- :class:`MaskShapeModel`: an unusual canonical mask shape (a robot, a person bending over,
  arms above the head). A small descriptor of the mask (:func:`mask_descriptor`), scored by
  its Mahalanobis distance to the training masks (mean and Ledoit-Wolf shrunk covariance,
  fitted by ``scripts/fit_mask_shape.py`` and shipped next to the weights as
  ``studio/weights/shadow_cnn_128.ood.json``).
- :func:`light_in_range`: a light outside the paper's App. C ranges that the training lights
  were drawn from (:mod:`studio.canonical.light_sampling`).
- :func:`root_doubt`: the lowest mask pixels, from which ``estimate_subject`` takes g, are
  probably not the feet (a hand hanging below them, a trailing foot, several blobs at the
  bottom).

Each returns a number or a short reason string; none raises on an unusual input, only on a
broken one (a corrupt statistics file, a mask whose feet rays miss the floor). The thresholds
and where they were measured are in each docstring; the mask statistics' own measurements are in
the JSON's ``source["measured"]``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from calib.camera import Camera
from calib.errors import InputError
from calib.fileio import read_json, write_json_atomic
from calib.plane import Plane
from calib.virtual import CanonicalFrame
from studio.canonical.canonicalize import BAND, SubjectEstimate, estimate_subject, image_up
from studio.canonical.light_sampling import LIGHT_HEIGHT, LIGHT_RADIUS

# ----- 1. the canonical mask's shape -------------------------------------------------------------

DESCRIPTOR_VERSION = 1
PROFILE_LEVELS = (0.1, 0.3, 0.5, 0.7, 0.9, 0.97)  # heights (fraction of the mask's height, from its bottom)
DESCRIPTOR_NAMES = (
    tuple(f"log_hu{i}" for i in range(1, 5))
    + ("fill", "log_aspect", "top", "bottom", "abs_centre_offset", "centroid_height", "solidity",
       "log_components")
    + tuple(f"width_{q}" for q in PROFILE_LEVELS) + tuple(f"span_{q}" for q in PROFILE_LEVELS)
    + tuple(f"runs_{q}" for q in PROFILE_LEVELS)
)
SHAPE_QUANTILE = 0.99  # the threshold is this quantile of the training entries' distances
MIN_COMPONENT = 0.005  # a connected component counts when it holds this fraction of the mask's area


def mask_descriptor(canon) -> np.ndarray:
    """(N, N) float or bool, canonical (the CNN's ``canonical_mask``, occupancy in [0, 1]) -> (D,) float.

    The mask is thresholded at 0.5 as the CNN sees it. Every entry is invariant under a
    left-right mirror (training mirrors its inputs), so a mirrored mask scores the same:

    - ``log_hu1..4``: ``-log10`` of OpenCV's first four Hu moments (positive by construction): the
      overall shape, scale-free. Hu 5-7 are left out: they change sign between similar shapes
      and vanish on symmetric ones, so their logs jump;
    - ``fill``: area / bounding-box area; ``log_aspect``: log(box width / box height);
    - ``top``, ``bottom``: the box's first and last rows / N (where the frame put the head and
      the feet; a wrong g or h moves them); ``abs_centre_offset``: |area-centroid column - (N-1)/2| / N;
    - ``centroid_height``: the centroid's height above the box bottom / box height (weight high
      or low: bending over, arms up); ``solidity``: area / convex-hull area (limbs spread);
    - ``log_components``: log of the number of connected parts holding at least
      ``MIN_COMPONENT`` of the area (1 for a person; a robot's detached feet give 3);
    - ``width_q``: occupied texels in the row at height q of the box (mean of 3 rows) / box
      height; ``span_q``: leftmost-to-rightmost extent in that row / box height; ``runs_q``: the
      number of separate runs of texels in that row once holes are filled (1 for a head, with or
      without gaps in its hair; 2 for two arms raised above it), for q in ``PROFILE_LEVELS``.

    An empty mask gives NaNs (:meth:`MaskShapeModel.distance` then reports infinity).
    """
    import cv2

    m = np.asarray(canon)
    m = (m >= 0.5) if m.dtype != bool else m
    n_names = len(DESCRIPTOR_NAMES)
    if m.ndim != 2 or not m.any():
        return np.full(n_names, np.nan)
    n = m.shape[0]
    u8 = m.astype(np.uint8)
    mo = cv2.moments(u8, binaryImage=True)
    log_hu = -np.log10(np.maximum(cv2.HuMoments(mo).ravel()[:4], 1e-30))
    rows = np.nonzero(m.any(axis=1))[0]
    cols = np.nonzero(m.any(axis=0))[0]
    top, bottom = rows[0], rows[-1]
    bh, bw = bottom - top + 1, cols[-1] - cols[0] + 1
    area = mo["m00"]
    cy, cx = mo["m01"] / area, mo["m10"] / area
    contours, _ = cv2.findContours(u8, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    hull = cv2.contourArea(cv2.convexHull(np.concatenate(contours)))
    _, _, stats, _ = cv2.connectedComponentsWithStats(u8, connectivity=8)
    parts = int(np.sum(stats[1:, cv2.CC_STAT_AREA] >= MIN_COMPONENT * area))
    filled = np.zeros_like(u8)
    cv2.drawContours(filled, contours, -1, 1, thickness=cv2.FILLED)
    widths, spans, runs = [], [], []
    for q in PROFILE_LEVELS:
        r = int(round(bottom - q * (bh - 1)))
        band = m[max(r - 1, top):min(r + 1, bottom) + 1]
        widths.append(band.sum(axis=1).mean() / bh)
        sp = [np.ptp(np.nonzero(row)[0]) + 1 if row.any() else 0 for row in band]
        spans.append(np.mean(sp) / bh)
        fband = filled[max(r - 1, top):min(r + 1, bottom) + 1].astype(np.int8)
        runs.append(np.mean(np.sum(np.diff(fband, axis=1, prepend=0) == 1, axis=1)))
    return np.array([*log_hu, area / (bh * bw), np.log(bw / bh), top / n, bottom / n,
                     abs(cx - (n - 1) / 2) / n, (bottom - cy) / bh, area / max(hull, 1.0),
                     np.log(max(parts, 1)), *widths, *spans, *runs], float)


def ledoit_wolf(z) -> tuple[np.ndarray, float]:
    """(K, D) float samples -> ((D, D) shrunk covariance, shrinkage in [0, 1]).

    Ledoit & Wolf (2004), "A well-conditioned estimator for large-dimensional covariance
    matrices": the sample covariance pulled towards ``mu I`` (mu = mean variance) by the
    shrinkage that minimises the expected Frobenius error (the formula of scikit-learn's
    ``ledoit_wolf_shrinkage``, which is not a dependency here).
    """
    x = np.asarray(z, float)
    x = x - x.mean(axis=0)
    k, d = x.shape
    emp = x.T @ x / k
    mu = np.trace(emp) / d
    x2 = x ** 2
    beta_ = np.sum(x2.T @ x2) / k
    delta_ = np.sum(emp ** 2)
    beta = (beta_ - delta_) / (d * k)
    delta = (delta_ - 2.0 * mu * np.trace(emp) + d * mu ** 2) / d
    beta = min(beta, delta)
    shrink = 0.0 if beta == 0 else float(beta / delta)
    return (1.0 - shrink) * emp + shrink * mu * np.eye(d), shrink


@dataclass(frozen=True, eq=False)
class MaskShapeModel:
    """Where the training canonical masks lie in descriptor space (:func:`mask_descriptor`).

    ``distance(canon)`` is the Mahalanobis distance ``sqrt(z^T P z)`` with
    ``z = (descriptor - mean) / scale`` and ``P`` the inverse of the Ledoit-Wolf shrunk
    covariance of the standardised training descriptors. ``threshold`` is the
    ``SHAPE_QUANTILE`` = 99th percentile of the training entries' own distances, so about 1% of
    training masks exceed it by construction.

    The shipped statistics (``scripts/fit_mask_shape.py /tmp/ood/ds /tmp/ood/ds_shape``: 6,144
    train entries of two N = 128 datasets made like the shipped weights' two, seed 0 and seed 1
    with 75% reshaped bodies): threshold 10.59 (median training distance 4.35), shrinkage 0.019.
    Measured with them: the test splits (unseen bodies and motions, 1,024 + 512 entries) have
    none over the threshold (99th percentiles 8.0 and 7.9); CesiumMan and makehuman:mh22
    walks (192 views each) none (medians 5.8 and 3.7); RobotExpressive (Walking, Running, Dance,
    Idle, Jump; 192 views each) all over (medians 30-80): its detached feet make 2-3 parts in
    half its masks, and without ``log_components`` 99-100% of its views are still over.

    Attributes:
        mean: (D,) float, the training descriptors' mean.
        scale: (D,) float, their standard deviations (1 where a feature is constant).
        precision: (D, D) float, the inverse shrunk covariance of the standardised descriptors.
        threshold: the distance above which a mask counts as unusual.
        source: where the statistics came from (datasets, entry counts, shrinkage, measurements).
    """

    mean: np.ndarray
    scale: np.ndarray
    precision: np.ndarray
    threshold: float
    source: dict = field(default_factory=dict)

    @classmethod
    def fit(cls, canons, source: dict | None = None, quantile: float = SHAPE_QUANTILE) -> "MaskShapeModel":
        """(K, N, N) training canonical masks (or (K, D) descriptors) -> the model."""
        x = np.asarray(canons)
        x = x if x.ndim == 2 else np.stack([mask_descriptor(c) for c in x])
        x = x[np.all(np.isfinite(x), axis=1)]
        if len(x) < 2 * x.shape[1]:
            raise InputError(f"mask shape model: {len(x)} usable masks is too few for {x.shape[1]} features")
        mean, scale = x.mean(axis=0), x.std(axis=0)
        scale = np.where(scale > 1e-9, scale, 1.0)
        cov, shrink = ledoit_wolf((x - mean) / scale)
        model = cls(mean, scale, np.linalg.inv(cov), np.inf, {**(source or {}), "entries": len(x), "shrinkage": shrink})
        d = model.distances(x)
        return cls(mean, scale, model.precision, float(np.quantile(d, quantile)),
                   {**model.source, "quantile": quantile})

    def distances(self, descriptors) -> np.ndarray:
        """(K, D) descriptors -> (K,) Mahalanobis distances (inf where a descriptor has NaN)."""
        z = (np.asarray(descriptors, float) - self.mean) / self.scale
        with np.errstate(invalid="ignore"):
            d2 = np.einsum("kd,de,ke->k", z, self.precision, z)
        return np.where(np.all(np.isfinite(z), axis=1), np.sqrt(np.maximum(d2, 0.0)), np.inf)

    def distance(self, canon) -> float:
        """(N, N) float or bool, canonical mask -> its Mahalanobis distance (inf if empty)."""
        return float(self.distances(mask_descriptor(canon)[None])[0])

    def unusual(self, canon) -> str | None:
        """A reason string when ``canon``'s distance exceeds the threshold, else None."""
        x = mask_descriptor(canon)
        d = float(self.distances(x[None])[0])
        if d <= self.threshold:
            return None
        if not np.isfinite(d):
            return "unusual mask shape: the canonical mask is empty"
        z = (x - self.mean) / self.scale
        k = int(np.argmax(np.abs(z)))
        share = round(100 * self.source.get("quantile", SHAPE_QUANTILE))
        return (f"unusual mask shape: distance {d:.1f} from the training masks ({share}% of them are under "
                f"{self.threshold:.1f}); most unlike them in {DESCRIPTOR_NAMES[k]} ({z[k]:+.0f} sd)")

    def to_dict(self) -> dict:
        """The JSON form (numbers to 10 significant digits)."""
        def r(a):
            return np.vectorize(lambda v: float(f"{v:.10g}"), otypes=[float])(a).tolist()

        return {"descriptor_version": DESCRIPTOR_VERSION, "features": list(DESCRIPTOR_NAMES),
                "threshold": round(self.threshold, 4), "mean": r(self.mean), "scale": r(self.scale),
                "precision": r(self.precision), "source": self.source}

    @classmethod
    def from_dict(cls, d, path="mask shape model") -> "MaskShapeModel":
        """Rebuild from :meth:`to_dict`; InputError naming ``path`` if a field is missing or wrong."""
        n = len(DESCRIPTOR_NAMES)
        try:
            version = d["descriptor_version"]
            mean, scale = np.asarray(d["mean"], float), np.asarray(d["scale"], float)
            prec, thr = np.asarray(d["precision"], float), float(d["threshold"])
            source = dict(d.get("source", {}))
        except (KeyError, TypeError, ValueError, AttributeError) as e:
            raise InputError(f"{path}: not a mask shape model ({type(e).__name__}: {e})") from None
        if version != DESCRIPTOR_VERSION:
            raise InputError(f"{path}: descriptor version {version!r}, but this code computes version "
                             f"{DESCRIPTOR_VERSION} (refit with scripts/fit_mask_shape.py)")
        ok = (mean.shape == (n,) and scale.shape == (n,) and prec.shape == (n, n) and np.all(scale > 0)
              and np.all(np.isfinite(prec)) and np.all(np.isfinite(mean)) and np.isfinite(thr) and thr > 0)
        if not ok:
            raise InputError(f"{path}: not a mask shape model (needs mean and scale of {n} features, a {n} x {n} "
                             "precision and a positive threshold)")
        return cls(mean, scale, prec, thr, source)

    @classmethod
    def beside(cls, weights) -> "MaskShapeModel | None":
        """The statistics shipped next to the CNN ``weights`` (:func:`default_path`), or None if there are none."""
        return cls.load(default_path(weights))

    def save(self, path) -> Path:
        return write_json_atomic(path, self.to_dict())

    @classmethod
    def load(cls, path=None) -> "MaskShapeModel | None":
        """The statistics at ``path`` (default: :func:`default_path`); None if the file is missing.

        A file that exists but is not valid JSON or not a model is an InputError naming it.
        """
        path = Path(path) if path is not None else default_path()
        if not path.is_file():
            return None
        return cls.from_dict(read_json(path, "mask shape model"), path)


def default_path(weights=None) -> Path:
    """The mask shape statistics next to ``weights`` (default: the shipped CNN): same stem + ``.ood.json``."""
    if weights is None:
        from studio.weights import SHADOW_CNN

        weights = SHADOW_CNN
    weights = Path(weights)
    return weights.with_name(weights.stem + ".ood.json")


# ----- 2. the light ------------------------------------------------------------------------------

LIGHT_RADIUS_TOL = 0.25  # metres; see light_in_range
LIGHT_HEIGHT_TOL = 0.05  # metres; see light_in_range


def light_in_range(frame: CanonicalFrame, light, floor: Plane | None = None) -> str | None:
    """None if ``light`` (3,) world lies in the training lights' range around ``frame``, else a reason.

    Training lights (paper App. C, :mod:`studio.canonical.light_sampling`) stand at a
    horizontal distance of ``LIGHT_RADIUS`` = 2-5 m from the subject's hip and
    ``LIGHT_HEIGHT`` = 1.75-3.5 m above the floor. Here the distance is measured from the
    frame's g across ``frame.up``, and the height above ``floor`` (default: along ``frame.up``
    from g, which lies on the floor).

    Tolerances: ``LIGHT_RADIUS_TOL`` = 0.25 m, because the training lights were placed around
    the true hip while the CNN's frame sits on the estimated g. Measured on the 6,144 train
    entries of the two datasets ``scripts/fit_mask_shape.py`` was run on (/tmp/ood/ds, seed 0, and
    /tmp/ood/ds_shape, seed 1 with reshaped bodies): the horizontal light distance from the
    entry's estimated g has 0.5th / 99.5th percentiles of 1.78-1.81 / 5.17-5.19 m (extremes 1.63 /
    5.47 m), and 99.6% of the entries lie within 2-5 m +- 0.25 m.
    ``LIGHT_HEIGHT_TOL`` = 0.05 m: the training heights are exact (measured 1.7505-3.4992 m above
    z = 0); the margin only absorbs a few centimetres of floor calibration.

    The camera-light angle theta was trained over all of 0-180 degrees, so it is never out of
    range by itself.
    """
    L = np.asarray(light, float).reshape(3)
    up = frame.up
    v = L - frame.g
    height = float(floor.signed_distance(L[None])[0]) if floor is not None else float(v @ up)
    radius = float(np.linalg.norm(v - (v @ up) * up))
    r0, r1 = LIGHT_RADIUS
    h0, h1 = LIGHT_HEIGHT
    if not (r0 - LIGHT_RADIUS_TOL <= radius <= r1 + LIGHT_RADIUS_TOL):
        return f"light {radius:.1f} m from the subject; training used {r0:g}-{r1:g} m"
    if not (h0 - LIGHT_HEIGHT_TOL <= height <= h1 + LIGHT_HEIGHT_TOL):
        return f"light {height:.2f} m above the floor; training used {h0:g}-{h1:g} m"
    return None


# ----- 3. the root -------------------------------------------------------------------------------

TORSO_BAND = (0.40, 0.70)  # levels (fraction of the mask's height from its bottom) that give the body's axis
ROOT_LATERAL_M = 0.35  # metres; see root_doubt
FOOT_SLAB = 0.10  # the bottom slab (fraction of the height) whose parts are candidate feet
FOOT_REACH = 0.04  # a part is a candidate if its bottom comes this close (fraction of the height) to the lowest
ROOT_SPREAD_M = 0.5  # metres; see root_doubt
_MAX_PIXELS = 6000


def _horizontal_angles(camera: Camera, pixels, up, ref) -> np.ndarray:
    """(K, 2) pixels -> (K,) angles (radians) about ``up`` of their rays from the horizontal direction ``ref``."""
    d = camera.rays(pixels)
    d = d - np.outer(d @ up, up)
    side = np.cross(up, ref)
    return np.arctan2(d @ side, d @ ref)


def root_evidence(mask, camera: Camera, floor: Plane | None = None, up=None,
                  estimate: SubjectEstimate | None = None) -> dict:
    """The two numbers :func:`root_doubt` tests, in metres (see there).

    Returns ``{"lateral": signed horizontal distance of g from the vertical plane through the
    camera and the torso's axis, "spread": largest distance between the candidate feet's floor
    points (0 with one candidate), "candidates": how many}``.
    """
    import cv2

    floor = floor or Plane.floor()
    up = floor.normal if up is None else np.asarray(up, float) / np.linalg.norm(up)
    m = np.asarray(mask) != 0
    est = estimate or estimate_subject(m, camera, floor, up)
    ys, xs = np.nonzero(m)
    px = np.stack([xs, ys], axis=1).astype(float)
    d = image_up(camera, px.mean(axis=0), up)
    s = px @ d
    lo, hi = s.min(), s.max()
    level = (s - lo) / max(hi - lo, 1.0)

    # (a) g against the body's axis: the vertical plane through the camera centre and the median
    # ray (about up) of the torso band contains every vertical line the torso's axis can be on
    c = camera.center
    to_g = est.g - c
    to_g = to_g - (to_g @ up) * up
    ref = to_g / max(np.linalg.norm(to_g), 1e-12)
    torso = px[(level >= TORSO_BAND[0]) & (level <= TORSO_BAND[1])]
    if len(torso) > _MAX_PIXELS:
        torso = torso[:: len(torso) // _MAX_PIXELS + 1]
    lateral = 0.0
    if len(torso):
        axis = float(np.median(_horizontal_angles(camera, torso, up, ref)))
        lateral = -float(np.linalg.norm(to_g) * np.sin(axis))  # g's angle from ref is 0

    # (b) several parts reach the bottom: each one's own root candidate
    slab = np.zeros(m.shape, np.uint8)
    near = level <= FOOT_SLAB
    slab[ys[near], xs[near]] = 1
    k, labels = cv2.connectedComponents(slab, connectivity=8)
    lab = labels[ys[near], xs[near]]
    pn, ln = px[near], level[near]
    cands = []
    for j in range(1, k):
        sel = lab == j
        lj = ln[sel]
        if lj.min() > FOOT_REACH:
            continue
        hits = camera.intersect_plane(pn[sel][lj <= lj.min() + BAND], floor)
        hits = hits[np.all(np.isfinite(hits), axis=1)]
        if len(hits):
            cands.append(hits.mean(axis=0))
    spread = 0.0
    if len(cands) > 1:
        p = np.array(cands)
        spread = float(np.max(np.linalg.norm(p[:, None] - p[None], axis=2)))
    return {"lateral": lateral, "spread": spread, "candidates": len(cands)}


def root_doubt(mask, camera: Camera, floor: Plane | None = None, up=None,
               estimate: SubjectEstimate | None = None) -> str | None:
    """None, or a reason why the lowest band of ``mask`` is probably not the feet (so g is off).

    ``mask``: (H, W) of ``camera``, subject = nonzero; ``floor`` default z = 0, ``up`` default its
    normal; ``estimate``: ``estimate_subject``'s result for this mask (computed if None).
    Two rules (:func:`root_evidence`), either fires:

    - **Lateral**: g lies more than ``ROOT_LATERAL_M`` = 0.35 m to the side of the body's axis,
      i.e. of the vertical plane through the camera centre and the median ray (about world up)
      of the mask pixels at ``TORSO_BAND`` = 40-70% of the mask's height (a hand hanging at the
      side, a trailing foot).
    - **Several feet**: two or more parts of the bottom ``FOOT_SLAB`` = 10% of the mask reach
      within ``FOOT_REACH`` = 4% of the height of the lowest pixel, and the floor points under
      their own lowest bands lie more than ``ROOT_SPREAD_M`` = 0.5 m apart (hands level with the
      feet, a wide stance, a long stride: the lowest band is one pick among several).

    Measured with ground-truth g (``studio.sequence`` truth), a doubt standing for "g error
    over 25 cm"; synthetic sequences of 24 frames x 8 cameras at 320 x 240 (``studio synth
    sequence``). The thresholds were chosen on RobotExpressive Running / Dance / Idle / Jump,
    CesiumMan and makehuman:mh25 (cmu_09_01_run), camera seed 1: precision 0.79, recall 0.26 over
    their 1,152 views. Checked on other sequences (camera seed 0): RobotExpressive Walking fires on
    33% of views, precision 0.67, recall 0.41 (55% of its views have g off by over 25 cm);
    CesiumMan fires on 6%, precision 0.83, recall 0.21; makehuman:mh22 (cmu_35_01_walk) never fires
    (24% of its views are over 25 cm, with a median 0.22 m across the line of sight and 0.23 m
    along it: a short stride, under both thresholds). On the training data
    (every 4th train entry of the two datasets of ``shadow_cnn_128.ood.json``) g is over 25 cm off
    in 27% of the entries (the lowest foot is not the one on the floor) and a doubt fires on 12%
    (precision 0.55-0.66): the CNN was trained on such estimated roots, so a doubt says g (where
    the shadow is placed) is unreliable more than that the CNN's input is unusual. The large errors
    it misses are mostly along the line of sight (a hand in front of the feet, the near foot in the
    air), which one silhouette cannot see.
    """
    ev = root_evidence(mask, camera, floor, up, estimate)
    if abs(ev["lateral"]) > ROOT_LATERAL_M:
        return (f"lowest mask pixels {abs(ev['lateral']):.2f} m to the side of the body's axis "
                f"(over {ROOT_LATERAL_M:g} m): probably not the feet, so g may be off")
    if ev["spread"] > ROOT_SPREAD_M:
        return (f"{ev['candidates']} separate parts reach the bottom of the mask, {ev['spread']:.2f} m apart "
                f"(over {ROOT_SPREAD_M:g} m): the lowest may not be the foot on the floor, so g may be off")
    return None
