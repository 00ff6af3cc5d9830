"""Fuzzing the sequence loader: sequence.json, truth/subject.json, folder layouts and image headers.
Any input gives a :class:`studio.sequence.Sequence` whose frames load, or one line of InputError."""

import json
import shutil
import struct
import tempfile
import zlib
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from studio.sequence import open_sequence
from studio.sequence.imagefile import PNG_SIGNATURE, header_size
from tests.fuzzing import FUZZ, JSON, load_or_one_line, mutated
from tests.studio.sequence_helpers import SIZE, disc_mask, make_sequence, write_calib

META = {"fps": 25, "n_frames": 2, "cameras": ["cam00", "cam01"], "character": "disc"}
SUBJECT = {"frames": [{"frame": 0, "g": [0.0, 0.0, 0.0], "h": 1.7}, {"frame": 1, "g": [0.1, 0.0, 0.0], "h": 1.7}]}


@pytest.fixture(scope="module")
def good(tmp_path_factory) -> Path:
    root = make_sequence(tmp_path_factory.mktemp("fuzz") / "seq", cams=("cam00", "cam01"), n_frames=2, meta=META)
    (root / "truth").mkdir()
    (root / "truth" / "subject.json").write_text(json.dumps(SUBJECT))
    return root


def _use(seq) -> None:
    """Everything a stage reads from a sequence that opened: fps, masks, images, truth."""
    assert seq.frames == sorted(seq.frames) and seq.names
    assert seq.fps > 0
    for f in seq.valid_frames:
        for n in seq.names:
            assert seq.mask(n, f).shape == seq.rig[n].image_size[::-1]
            seq.image(n, f)
        if seq.truth is not None and f in seq.truth.frames:
            assert seq.truth.h(f) > 0 and np.all(np.isfinite(seq.truth.g(f)))


def _open_and_use(root: Path) -> None:
    seq = load_or_one_line(open_sequence, root)
    if seq is not None:
        load_or_one_line(_use, seq)


@FUZZ
@given(meta=mutated(META) | JSON)
def test_sequence_json_opens_or_says_why_on_one_line(good, meta):
    (good / "sequence.json").write_text(json.dumps(meta))
    _open_and_use(good)


@FUZZ
@given(subject=mutated(SUBJECT) | JSON)
def test_truth_subject_json_opens_or_says_why_on_one_line(good, subject):
    (good / "sequence.json").write_text(json.dumps(META))
    (good / "truth" / "subject.json").write_text(json.dumps(subject))
    _open_and_use(good)


def _png(width: int, height: int, body: bytes = b"") -> bytes:
    """A PNG signature and IHDR chunk of ``width`` x ``height`` (8-bit grey), then ``body``."""
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return PNG_SIGNATURE + struct.pack(">I", 13) + b"IHDR" + ihdr + struct.pack(">I", zlib.crc32(b"IHDR" + ihdr)) + body


def _good_png(size=SIZE) -> bytes:
    return cv2.imencode(".png", disc_mask(0, 0, size))[1].tobytes()


CONTENT = st.one_of(
    st.just(b"good"), st.just(b"wrong size"), st.binary(max_size=40),
    st.builds(lambda w, h, b: _png(w, h, b), st.sampled_from([0, 1, SIZE[0], 2**31 - 1, 2**32 - 1]),
              st.sampled_from([0, SIZE[1], 2**31 - 1]), st.binary(max_size=20)),
    st.builds(lambda b: b"\xff\xd8" + b, st.binary(max_size=30)),
    st.builds(lambda n: _good_png()[:n], st.integers(0, 120)))
NAMES = st.sampled_from(["000000.png", "000001.png", "000000.PNG", "000001.jpg", "000002.jpeg", "0000000.png",
                         "000000.png.bak", "frame.png", "000000"])
FILE = st.tuples(st.sampled_from(["cam00", "cam01", "cam02", "truth", ".hidden", "cam00/masks/x"]),
                 st.sampled_from(["masks", "images", "masks.mp4", "images.mp4"]), NAMES, CONTENT)


def _write_layout(root: Path, files, calib_cams) -> None:
    write_calib(root / "calib.json", cams=calib_cams)
    for cam, media, name, content in files:
        data = {b"good": _good_png(), b"wrong size": _good_png((16, 16))}.get(content, content)
        path = root / cam / media if media.endswith(".mp4") else root / cam / media / name
        if path.exists() or any(p.is_file() for p in path.parents if root in p.parents):
            continue
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)


@FUZZ
@given(files=st.lists(FILE, max_size=8),
       calib_cams=st.sampled_from([("cam00",), ("cam00", "cam01"), ("cam00", "cam01", "cam02")]))
def test_folder_layouts_open_or_say_why_on_one_line(tmp_path, files, calib_cams):
    root = Path(tempfile.mkdtemp(dir=tmp_path)) / "seq"
    try:
        _write_layout(root, files, calib_cams)
        _open_and_use(root)
    finally:
        shutil.rmtree(root.parent)


@FUZZ
@given(content=CONTENT, suffix=st.sampled_from([".png", ".jpg"]))
def test_image_headers_give_a_size_or_one_line(tmp_path, content, suffix):
    path = tmp_path / f"000000{suffix}"
    path.write_bytes({b"good": _good_png(), b"wrong size": _good_png((16, 16))}.get(content, content))
    size = load_or_one_line(header_size, path, names=path)
    assert size is None or (len(size) == 2 and min(size) > 0)
