"""Shared pytest fixtures. Fixtures are generated small in tmp_path, or live in tests/data."""

import os
from pathlib import Path

import pytest

SHARED = Path(__file__).resolve().parents[1].parent / "shared"
DATA = Path(__file__).resolve().parent / "data"

os.environ.setdefault("OMP_NUM_THREADS", "2")


@pytest.fixture
def shared_assets() -> Path:
    """../shared/assets, present on developer and CI machines only; skips elsewhere."""
    p = SHARED / "assets"
    if not p.is_dir():
        pytest.skip("../shared/assets is not on this machine")
    return p
