"""Virtual cameras: the canonical shadow and canonical segmentation cameras (docs/design.md).

Both canonical planes are pinhole cameras that look at the body centre
``O = g + (h / 2) up`` and frame a square of side ``s = pad * h`` metres on the plane
through O facing them, rasterised at N x N:

- the *canonical shadow* camera sits at the light L;
- the *canonical segmentation* camera sits at the real camera's centre C (a pure
  rotation of the real camera, so the real mask maps to it by a homography).

Image axes: rows run down along -up_L (up projected on the plane), columns along
``right = n x up_L`` with ``n = (O - eye) / |O - eye|`` the viewing direction (so the
texture reads as the eye sees it, not mirrored).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from calib.camera import Camera
from calib.errors import InputError

DEFAULT_PAD = 1.3
OVERHEAD = 0.999  # |n . up| past which an eye is "straight above" the subject (CanonicalFrame.overhead)


@dataclass(frozen=True, eq=False)
class CanonicalFrame:
    """Where the subject is, and how big the canonical texture is.

    Attributes:
        g: (3,) float, world: the subject's floor contact point.
        h: subject height in metres (> 0).
        up: (3,) float, world: unit up.
        n: texture size N (pixels per side).
        pad: texture side / height (>= 1 so limbs are not cut).
    """

    g: np.ndarray
    h: float
    n: int = 128
    pad: float = DEFAULT_PAD
    up: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))

    def __post_init__(self):
        if not (np.isfinite(self.h) and self.h > 0):
            raise InputError(f"canonical frame: height must be positive, got {self.h}")
        object.__setattr__(self, "g", np.asarray(self.g, float).reshape(3))
        up = np.asarray(self.up, float)
        object.__setattr__(self, "up", up / np.linalg.norm(up))

    @property
    def center(self) -> np.ndarray:
        """(3,) float, world: the body centre O = g + h/2 up."""
        return self.g + 0.5 * self.h * self.up

    @property
    def side(self) -> float:
        """s = pad * h: the texture's side in metres on the canonical plane."""
        return self.pad * self.h

    def camera(self, eye, name: str = "canonical") -> Camera:
        """The canonical camera at ``eye`` (3,) world (the light L or a camera centre C)."""
        eye = np.asarray(eye, float)
        O = self.center
        dist = np.linalg.norm(O - eye)
        if dist < 1e-6:
            raise InputError(f"{name}: the eye is at the subject's centre")
        f = self.n * dist / self.side
        c = (self.n - 1) / 2
        K = [[f, 0, c], [0, f, c], [0, 0, 1]]
        return Camera.look_at(eye, O, self.up, K=K, image_size=(self.n, self.n), name=name)

    def overhead(self, eye) -> bool:
        """True when ``eye`` (3,) world is almost straight above (or below) the body centre O,
        ``|n . up| > OVERHEAD``: the texture's up axis is then ill-conditioned (straight above,
        :meth:`Camera.look_at` falls back to a fixed world axis). :meth:`camera` does not warn;
        the callers that know the eye say so once (``studio.pipeline.plausible``)."""
        d = self.center - np.asarray(eye, float)
        dist = np.linalg.norm(d)
        return bool(dist > 0 and abs(d @ self.up) / dist > OVERHEAD)

    def normal(self, eye) -> np.ndarray:
        """(3,) float, world: the canonical plane's unit normal (O - eye) / |O - eye| for ``eye`` (3,) world."""
        d = self.center - np.asarray(eye, float)
        return d / np.linalg.norm(d)

    def mapped(self, similarity) -> "CanonicalFrame":
        """The same frame in another world: ``similarity`` (a :class:`calib.similarity.Similarity`)
        maps g, scales h and turns up; N and pad are kept (the texture does not change)."""
        s = similarity
        return CanonicalFrame(s.points(self.g), s.length(self.h), n=self.n, pad=self.pad, up=s.directions(self.up))

    def to_dict(self, eye=None) -> dict:
        """The frame's saved form (the one every writer uses; read back by :meth:`from_dict`).

        It holds what defines the frame, ``g``, ``h``, ``up``, ``n`` and ``pad``, and what
        follows from it, the centre ``O`` and the side ``size`` in metres. With an ``eye``
        (3,) world (a light), the plane's ``eye`` and ``normal`` are added.
        """
        d = {"g": _floats(self.g), "h": float(self.h), "up": _floats(self.up), "n": int(self.n),
             "pad": float(self.pad), "center": _floats(self.center), "size": float(self.side)}
        if eye is not None:
            d["eye"], d["normal"] = _floats(eye), _floats(self.normal(eye))
        return d

    @classmethod
    def from_dict(cls, d: dict, where: str = "canonical frame") -> "CanonicalFrame":
        """The frame written by :meth:`to_dict`; one-line InputError if a field is missing or
        the derived fields (centre, size, normal) disagree with the defining ones."""
        try:
            frame = cls(np.asarray(d["g"], float), float(d["h"]), n=int(d["n"]), pad=float(d["pad"]),
                        up=np.asarray(d["up"], float))
        except (KeyError, TypeError, ValueError) as e:
            raise InputError(f"{where}: needs g, h, up, n and pad ({e!r})") from None
        checks = [("center", frame.center), ("size", frame.side)]
        if "eye" in d:
            checks.append(("normal", frame.normal(d["eye"])))
        for key, value in checks:
            if key in d and not np.allclose(np.asarray(d[key], float), value, rtol=1e-6, atol=1e-6):
                raise InputError(f"{where}: {key} {d[key]} does not follow from g, h, up and pad "
                                 f"(expected {np.round(value, 6).tolist()})")
        return frame

    def gobo_corners(self, light, distance) -> np.ndarray:
        """(4, 3) float, world: the canonical shadow's quad at ``distance`` metres from ``light``.

        The quad faces the light and has side ``s * distance / |O - L|`` (similar
        triangles), so it casts exactly the canonical shadow. Corners in texture order:
        top-left, top-right, bottom-right, bottom-left (as the image's rows and columns).
        """
        cam = self.camera(light)
        L = np.asarray(light, float)
        half = 0.5 * self.side * distance / np.linalg.norm(self.center - L)
        x, y, z = cam.R  # camera axes in world: right, down, forward
        mid = L + distance * z
        return np.stack([mid - half * x - half * y, mid + half * x - half * y,
                         mid + half * x + half * y, mid - half * x + half * y])


def _floats(v) -> list[float]:
    return [float(x) for x in np.ravel(v)]


def canonical_homography(camera: Camera, frame: CanonicalFrame) -> np.ndarray:
    """(3, 3) float: maps ideal (undistorted) pixels of ``camera`` to canonical-mask pixels.

    The canonical segmentation camera shares ``camera``'s centre, so the map is the pure
    rotation homography ``K_v R_v R^T K^-1``.
    """
    v = frame.camera(camera.center, name=f"{camera.name}/canonical")
    return v.K @ v.R @ camera.R.T @ np.linalg.inv(camera.K)
