"""Body shape: MakeHuman macro targets combined from BodyParams, joints from the morphed mesh.

Everything here is in MakeHuman's mesh frame (decimetres, Y up, facing +Z); ``to_world``
converts to the project's world frame (metres, Z up; the body faces -Y, its left is +X).
"""
from __future__ import annotations

import numpy as np

from .assets import body_data, target_basis
from .params import HEIGHT_SLIDER, BodyParams


def _axis_weights(v: float) -> dict[str, float]:
    """MakeHuman's min/average/max weights of a slider in [0, 1]."""
    hi, lo = max(0.0, 2 * v - 1), max(0.0, 1 - 2 * v)
    return {"max": hi, "min": lo, "average": 1.0 - hi - lo}


def variable_weights(p: BodyParams) -> dict[str, float]:
    """Weight of every name token of a macro target file, for body ``p``."""
    old = (p.age - 0.5) / 0.5                      # adult ages only: young 0.5 .. old 1.0
    w = {"female": 1.0 - p.gender, "male": p.gender, "young": 1.0 - old, "old": old}
    lo, hi = HEIGHT_SLIDER
    sliders = {"muscle": p.muscle, "weight": p.weight, "height": lo + (hi - lo) * p.height}
    for var, v in sliders.items():
        w.update({f"{k}{var}": x for k, x in _axis_weights(v).items()})
    prop = _axis_weights(p.proportions)
    w.update(idealproportions=prop["max"], uncommonproportions=prop["min"])
    return w


def macro_weights(p: BodyParams, names: np.ndarray) -> np.ndarray:
    """``(T,)`` weight per packed target: the product of its name tokens' weights."""
    w = variable_weights(p)
    out = np.ones(len(names))
    for i, name in enumerate(names):
        for tok in str(name).replace("/", "-").split("-"):
            out[i] *= w.get(tok, 1.0)      # group prefixes (ethnic, universal, ...) weigh 1
    return out


def morphed_base(p: BodyParams) -> np.ndarray:
    """``(19158, 3) float`` all base-mesh vertices (helpers included) with the macro targets, dm."""
    d = body_data()
    coef = macro_weights(p, d["target_names"]) @ d["target_coef"]
    delta = (coef.astype(np.float32) @ target_basis()).reshape(-1, 3)
    return d["base_verts"].astype(np.float64) + delta


def joints(verts: np.ndarray, end: str) -> np.ndarray:
    """``(B, 3)`` bone heads (``end="head"``) or tails: means of the mhskel vertex references.

    verts: ``(19158, 3)`` base-mesh vertices in any frame; the result is in the same frame.
    """
    d = body_data()
    refs, ptr = d[f"{end}_refs"].astype(np.int64), d[f"{end}_ptr"]
    sums = np.add.reduceat(verts[refs], ptr[:-1], axis=0)
    return sums / np.diff(ptr)[:, None]


MH_TO_WORLD = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]) * 0.1


def to_world(points_mh: np.ndarray) -> np.ndarray:
    """``(N, 3)`` MakeHuman frame (dm, Y up) -> ``(N, 3)`` world (m, Z up)."""
    return points_mh @ MH_TO_WORLD.T
