"""The MakeHuman character: a shaped, dressed, skinned body driven by a retargeted motion."""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from calib.errors import InputError
from .assets import body_data
from .params import BodyParams
from .proportions import Proportions, reshape_rest
from .proxy import deleted_verts, fit_proxy, proxy_faces, proxy_weights
from .retarget import Motion, load_motion
from .shape import joints, morphed_base, to_world
from .skinning import axis_angle_matrices, forward_kinematics, nlerp, quat_to_matrices, skin

FLOOR_WINDOW_S = 0.25  # half-window of the lower envelope that puts the feet on z = 0


def skin_matrix() -> sp.csr_matrix:
    """``(19158, B)`` sparse skin weights of all base vertices (rows sum to 1)."""
    d = body_data()
    n_bones = len(d["bone_names"])
    return sp.csr_matrix((d["weight_vals"].astype(np.float64),
                          (d["weight_rows"].astype(np.int64), d["weight_cols"].astype(np.int64))),
                         shape=(len(d["base_verts"]), n_bones))


def dressed_rest(params: BodyParams):
    """Rest mesh of the drawn surface: body group (minus hidden parts) plus proxies.

    Returns ``(rest (V, 3) world, faces (F, 3) int64, weights (V, B) csr, base (19158, 3) dm)``.
    """
    base = morphed_base(params)
    proxies = params.clothes + ((params.hair,) if params.hair else ())
    body_faces = body_data()["body_faces"].astype(np.int64)
    hidden = np.zeros(len(base), bool)
    hidden[deleted_verts(proxies)] = True
    body_faces = body_faces[~hidden[body_faces].any(1)]
    used, inverse = np.unique(body_faces, return_inverse=True)
    skin_all = skin_matrix()
    parts, faces, weights = [base[used]], [inverse.reshape(-1, 3)], [skin_all[used]]
    offset = len(used)
    for name in proxies:
        parts.append(fit_proxy(base, name))
        faces.append(proxy_faces(name) + offset)
        weights.append(proxy_weights(name, skin_all))
        offset += len(parts[-1])
    rest = to_world(np.concatenate(parts))
    return rest, np.concatenate(faces), sp.vstack(weights).tocsr(), base


class MakeHumanCharacter:
    """A MakeHuman body posed by a BVH clip (see :class:`studio.synth.character.Character`).

    Vertices are world metres, Z up; the body faces -Y at rest and its feet rest on z = 0
    (the clip's floor is fitted to the lowest point of sampled frames, see ``_clip_floor``).
    ``root_motion=False`` keeps the body in place horizontally (vertical bobbing stays).
    ``proportions`` rescales the skeleton's parts in the rest pose (:mod:`.proportions`).
    """

    def __init__(self, params: BodyParams, motion: Motion | str, *, root_motion: bool = True,
                 name: str | None = None, proportions: Proportions | None = None):
        from scipy.spatial.transform import Rotation

        self.params = params
        self._motion = load_motion(motion) if isinstance(motion, str) else motion
        self.motion = self._motion.name
        self.name = name or "makehuman:custom"
        self.fps = float(self._motion.fps)
        self.n_frames = self._motion.n_frames
        self._rest, self.faces, self._weights, base = dressed_rest(params)
        d = body_data()
        self.bone_names = [str(n) for n in d["bone_names"]]
        self._parents = d["bone_parents"].astype(np.int64)
        self._heads = to_world(joints(base, "head"))
        if proportions is not None:
            self._rest, self._heads = reshape_rest(self._rest, self._weights, self._heads, self._parents,
                                                   self.bone_names, proportions)
        lift = self._rest[:, 2].min()
        self._rest[:, 2] -= lift
        self._heads[:, 2] -= lift
        feet = [self.bone_names.index("foot.L"), self.bone_names.index("foot.R")]
        self.hip_height = float(self._heads[0, 2] - self._heads[feet, 2].mean())
        root = self._motion.root * self.hip_height
        if not root_motion:
            root[:, :2] = 0.0
        self._root = root
        n_b = len(self.bone_names)
        self._quats = Rotation.from_matrix(self._motion.local.reshape(-1, 3, 3)).as_quat() \
            .reshape(self.n_frames, n_b, 4)
        self._floor = np.zeros(self.n_frames)
        self._floor = self._clip_floor()

    @property
    def height(self) -> float:
        """Rest-pose height of the drawn surface, metres."""
        return float(np.ptp(self._rest[:, 2]))

    def rest_vertices(self) -> np.ndarray:
        """``(V, 3)`` the drawn surface in the rest pose, world metres, feet on z = 0."""
        return self._rest.copy()

    def vertices(self, frame: int) -> np.ndarray:
        """``(V, 3) float`` world-frame vertices at integer ``frame`` (0 .. n_frames - 1)."""
        f = self._check_frame(frame)
        return self._pose(self._motion.local[int(f)], self._root[int(f)], f)

    def pose_vertices(self, frame: float, perturb: np.ndarray | None = None) -> np.ndarray:
        """``(V, 3)`` vertices at a fractional frame, optionally with joint perturbations.

        frame: in [0, n_frames - 1]; between frames, rotations are interpolated (nlerp) and
        the root linearly. perturb: ``(B, 3)`` axis-angle radians per bone (``bone_names``
        order), applied in each bone's parent frame after the motion's rotation.
        """
        f = self._check_frame(frame)
        i0 = int(np.floor(f))
        i1, a = min(i0 + 1, self.n_frames - 1), f - i0
        local = quat_to_matrices(nlerp(self._quats[i0], self._quats[i1], a))
        if perturb is not None:
            perturb = np.asarray(perturb, float)
            if perturb.shape != (len(self.bone_names), 3):
                raise InputError(f"perturb must have shape ({len(self.bone_names)}, 3), got {perturb.shape}")
            local = local @ axis_angle_matrices(perturb)
        return self._pose(local, (1 - a) * self._root[i0] + a * self._root[i1], f)

    def random_perturbation(self, rng: np.random.Generator, sigma_deg: float = 4.0) -> np.ndarray:
        """``(B, 3)`` random axis-angle perturbation (normal, ``sigma_deg`` per axis; root none)."""
        p = rng.normal(0.0, np.radians(sigma_deg), (len(self.bone_names), 3))
        p[0] = 0.0
        return p

    def _pose(self, local: np.ndarray, root: np.ndarray, frame: float) -> np.ndarray:
        floor = np.interp(frame, np.arange(self.n_frames), self._floor)
        root_head = self._heads[0] + root - np.array([0.0, 0.0, floor])
        transforms = forward_kinematics(local, self._heads, self._parents, root_head)
        return skin(self._weights, self._rest, transforms)

    def _check_frame(self, frame: float) -> float:
        if not 0 <= frame <= self.n_frames - 1:
            raise InputError(f"frame {frame} outside motion {self.motion!r} (0 .. {self.n_frames - 1})")
        return float(frame)

    def _clip_floor(self) -> np.ndarray:
        """``(n_frames,)`` floor height per frame: the smoothed lower envelope of the lowest vertex.

        Mocap floors drift and some clips climb uneven terrain; the minimum over a window of
        +-FLOOR_WINDOW_S seconds (longer than a run's flight phase) keeps the stance foot on
        z = 0 while jumps and flight phases stay in the air.
        """
        from scipy.ndimage import minimum_filter1d, uniform_filter1d

        low = np.array([self.vertices(f)[:, 2].min() for f in range(self.n_frames)])
        size = 2 * max(1, int(round(FLOOR_WINDOW_S * self.fps))) + 1
        envelope = minimum_filter1d(low, size, mode="nearest")
        return uniform_filter1d(envelope, size, mode="nearest")
