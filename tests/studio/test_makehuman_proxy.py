"""Clothes and hair: .mhclo binding against the shipped garment meshes (needs ../shared)."""
from pathlib import Path

import numpy as np
import pytest

from studio.synth.makehuman import BodyParams
from studio.synth.makehuman.proxy import fit_proxy
from studio.synth.makehuman.shape import morphed_base

SHARED = Path(__file__).resolve().parents[2] / ".." / "shared" / "assets" / "makehuman"


def obj_vertices(path: Path) -> np.ndarray:
    return np.array([[float(x) for x in ln.split()[1:4]] for ln in path.read_text().splitlines()
                     if ln.startswith("v ")])


@pytest.mark.skipif(not SHARED.exists(), reason="../shared assets not present")
@pytest.mark.parametrize("name, gender, tol_dm", [
    ("female_casualsuit01", 0.0, 0.15), ("male_casualsuit04", 1.0, 0.2), ("shoes01", 1.0, 0.1),
    ("bob02", 0.0, 0.2)])
def test_binding_reproduces_shipped_garment(name, gender, tol_dm):
    folder = SHARED / ("hair" if name == "bob02" else "clothes") / name
    ref = obj_vertices(folder / f"{name}.obj")
    fitted = fit_proxy(morphed_base(BodyParams(gender=gender)), name)
    err = np.linalg.norm(fitted - ref, axis=1)
    assert err.mean() < tol_dm, err.mean()


def test_garment_follows_the_body_shape():
    thin, heavy = (morphed_base(BodyParams(weight=w)) for w in (0.0, 1.0))
    width = [np.ptp(fit_proxy(b, "male_casualsuit04")[:, 0]) for b in (thin, heavy)]
    assert width[1] > width[0]
