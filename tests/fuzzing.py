"""Shared pieces of the loaders' fuzz tests (hypothesis): JSON-like values, mutations of a good
document, and the property every loader must keep: a valid object or one line of
:class:`calib.errors.InputError`, within a time limit (no hang)."""

from __future__ import annotations

import os
import signal
from contextlib import contextmanager

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from calib.errors import InputError

# few examples per test, always the same ones: the fuzz tests together stay within a few seconds of
# the suite. STUDIO_FUZZ_EXAMPLES=2000 explores more, with fresh random examples each run.
EXAMPLES = int(os.environ.get("STUDIO_FUZZ_EXAMPLES", "0"))
FUZZ = settings(max_examples=EXAMPLES or 40, deadline=None, derandomize=not EXAMPLES, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
TIME_LIMIT_S = 10.0

SCALARS = (st.none() | st.booleans() | st.integers() | st.integers(min_value=10**300, max_value=10**400)
           | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=8)
           | st.sampled_from(["188", "1e3", "", "NaN", "m", "mm"]))
JSON = st.recursive(SCALARS, lambda kids: st.lists(kids, max_size=4)
                    | st.dictionaries(st.text(max_size=6), kids, max_size=4), max_leaves=12)


class Hang(Exception):
    """A loader ran past :data:`TIME_LIMIT_S`."""


@contextmanager
def time_limit(seconds: float = TIME_LIMIT_S):
    """Raise :class:`Hang` if the body runs longer than ``seconds`` (SIGALRM; main thread only)."""
    def _raise(signum, frame):
        raise Hang(f"still running after {seconds} s")

    old = signal.signal(signal.SIGALRM, _raise)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def load_or_one_line(load, *args, names=None):
    """``load(*args)``'s result, or None after an InputError whose message is one line that starts
    with ``names`` (the file, when given). Any other exception, or a hang, fails the test."""
    with time_limit():
        try:
            return load(*args)
        except InputError as e:
            msg = str(e)
            assert msg and "\n" not in msg, repr(msg)
            if names is not None:
                assert msg.startswith(str(names)), msg
            return None


def paths(doc, prefix=()):
    """Every key path into the nested dicts and lists of ``doc``, e.g. ("cameras", "cam00", "K", 0)."""
    out = [prefix] if prefix else []
    items = doc.items() if isinstance(doc, dict) else enumerate(doc) if isinstance(doc, list) else ()
    for k, v in items:
        out += paths(v, prefix + (k,))
    return out


def mutate(doc, path, value, delete: bool = False):
    """``doc`` (nested dicts and lists, changed in place) with the entry at ``path`` set to ``value``
    or removed."""
    parent = doc
    for k in path[:-1]:
        parent = parent[k]
    if delete and isinstance(parent, dict):
        del parent[path[-1]]
    else:
        parent[path[-1]] = value
    return doc


@st.composite
def mutated(draw, good: dict, max_changes: int = 3):
    """A deep copy of the JSON document ``good`` with 1..max_changes entries replaced or removed."""
    import copy

    doc = copy.deepcopy(good)
    for _ in range(draw(st.integers(1, max_changes))):
        options = paths(doc)
        if not options:
            break
        mutate(doc, draw(st.sampled_from(options)), draw(JSON), delete=draw(st.booleans()))
    return doc
