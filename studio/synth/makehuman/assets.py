"""Loading the packed MakeHuman run-time assets (written by scripts/pack_makehuman_assets.py)."""
from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from calib.errors import InputError

ASSETS = Path(__file__).resolve().parents[2] / "assets"
MH_DIR = ASSETS / "makehuman"
PROXY_DIR = MH_DIR / "proxies"
MOTION_DIR = ASSETS / "motions"


@functools.lru_cache(maxsize=1)
def body_data() -> dict[str, np.ndarray]:
    """The packed base mesh, skeleton, weights and macro targets (see the packing script)."""
    path = MH_DIR / "body.npz"
    if not path.exists():
        raise InputError(f"{path}: missing; run scripts/pack_makehuman_assets.py")
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


@functools.lru_cache(maxsize=1)
def target_basis() -> np.ndarray:
    """``(R, V * 3) float32`` dequantised orthogonal basis of the macro targets (decimetres)."""
    d = body_data()
    hi = d["target_basis_hi"].astype(np.float32) * d["target_scale_hi"][:, None]
    lo = d["target_basis_lo"].astype(np.float32) * d["target_scale_lo"][:, None]
    return np.concatenate([hi, lo])


def proxy_names(kind: str | None = None) -> list[str]:
    """Shipped proxies (garments, shoes, hair), optionally of one kind ("suit", "shoes", "hair")."""
    names = sorted(p.stem for p in PROXY_DIR.glob("*.npz"))
    return [n for n in names if kind is None or str(proxy_data(n)["kind"]) == kind]


@functools.lru_cache(maxsize=None)
def proxy_data(name: str) -> dict[str, np.ndarray]:
    """One packed .mhclo proxy: refs (N, 3), weights (N, 3), offsets (N, 3), faces (T, 3), ..."""
    path = PROXY_DIR / f"{name}.npz"
    if not path.exists():
        raise InputError(f"unknown MakeHuman proxy {name!r} (no {path}); "
                         f"shipped: {', '.join(sorted(p.stem for p in PROXY_DIR.glob('*.npz')))}")
    with np.load(path) as z:
        return {k: z[k] for k in z.files}
