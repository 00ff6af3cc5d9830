"""Shared pytest fixtures. Fixtures are generated small in tmp_path, or live in tests/data."""

import os
from pathlib import Path

import pytest

SHARED = Path(__file__).resolve().parents[1].parent / "shared"
DATA = Path(__file__).resolve().parent / "data"


def pytest_configure(config):
    """OpenMP threads (torch's too) per test process, unless OMP_NUM_THREADS is set already: 2 in a
    plain run, and the cores shared out among pytest-xdist's workers (``-n 2``, pyproject's default),
    so 2 cores run 2 single-threaded workers. Two workers with 2 spinning OpenMP threads each took
    89 s here instead of 70 s. The xdist controller runs no tests and sets nothing, so its workers
    (which inherit its environment) choose for themselves."""
    if getattr(config.option, "numprocesses", None) and not hasattr(config, "workerinput"):
        return  # the xdist controller
    workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    os.environ.setdefault("OMP_NUM_THREADS", str(min(2, max(1, cores // workers))))


@pytest.fixture
def shared_assets() -> Path:
    """../shared/assets, present on developer and CI machines only; skips elsewhere."""
    p = SHARED / "assets"
    if not p.is_dir():
        pytest.skip("../shared/assets is not on this machine")
    return p
