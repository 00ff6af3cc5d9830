import os
import stat

import pytest

from calib.errors import InputError
from calib.fileio import atomic_path, check_writable, write_json_atomic, write_text_atomic


def test_existing_file_is_not_overwritten_without_force(tmp_path):
    path = tmp_path / "a.json"
    write_json_atomic(path, {"a": 1})
    with pytest.raises(InputError, match="already exists"):
        write_json_atomic(path, {"a": 2}, force=False)
    assert check_writable(path, force=True) == path


def test_failed_write_leaves_nothing_behind(tmp_path):
    path = tmp_path / "b.txt"
    write_text_atomic(path, "old")
    with pytest.raises(RuntimeError):
        with atomic_path(path) as tmp:
            tmp.write_text("half")
            raise RuntimeError("crash")
    assert path.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.txt"]


def test_atomic_files_get_the_usual_permissions(tmp_path):
    mask = os.umask(0o022)
    try:
        path = write_text_atomic(tmp_path / "a.txt", "x")
    finally:
        os.umask(mask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o644


def test_read_json_errors_name_the_file(tmp_path):
    from calib.fileio import read_json

    with pytest.raises(InputError, match="scene file not found"):
        read_json(tmp_path / "none.json", "scene file")
    bad = tmp_path / "bad.json"
    bad.write_text("{oops")
    with pytest.raises(InputError, match=r"bad\.json: not valid JSON"):
        read_json(bad)


def test_an_os_error_names_the_final_path_and_leaves_nothing(tmp_path):
    import errno

    target = tmp_path / "mesh.ply"
    with pytest.raises(OSError) as got:
        with atomic_path(target) as tmp:
            raise OSError(errno.ENOSPC, "No space left on device", str(tmp))
    assert got.value.errno == errno.ENOSPC and got.value.filename == str(target)
    assert list(tmp_path.iterdir()) == []


def test_an_output_folder_that_cannot_be_made_is_refused_before_any_work(tmp_path):
    from calib.errors import OutputError
    from calib.fileio import check_output_dir, os_error_reason

    afile = tmp_path / "afile"
    afile.write_text("x")
    with pytest.raises(OutputError, match="exists and is not a folder"):
        check_output_dir(afile, force=True)
    with pytest.raises(OutputError, match=r"afile is a file, not a folder\); nothing was written"):
        check_output_dir(afile / "sub" / "out")
    (tmp_path / "done").mkdir()
    with pytest.raises(InputError, match="already exists"):
        check_output_dir(tmp_path / "done")
    assert check_output_dir(tmp_path / "new" / "out") == tmp_path / "new" / "out"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "done"]  # the check wrote nothing
    assert os_error_reason(OSError(30, "Read-only file system")) == "read-only file system"


def test_an_interrupt_anywhere_in_an_atomic_write_leaves_no_temporary_file(tmp_path):
    """Ctrl-C raises KeyboardInterrupt between two bytecodes, any two: raise it at each bytecode of
    an atomic write in turn (what it calls included) and check that the folder holds the old or the
    new file and nothing else. tempfile.mkstemp was such a gap: it made the file, then ran Python
    before returning the name, and a Ctrl-C there left ``.INCOMPLETE.*.json`` behind (a flaky
    tests/studio/test_faults.py on a busy machine)."""
    import itertools
    import sys

    path = tmp_path / "INCOMPLETE.json"
    write_text_atomic(path, "-1")
    n, finished = 0, False
    while not finished:
        n, seen = n + 1, itertools.count(1)

        def opcode(frame, event, arg):
            if event == "opcode" and next(seen) == n:
                raise KeyboardInterrupt  # an error in a trace function also removes it
            return opcode

        def call(frame, event, arg):
            frame.f_trace_opcodes = True
            return opcode

        sys.settrace(call)
        try:
            write_text_atomic(path, str(n))
            finished = True
        except KeyboardInterrupt:
            pass
        finally:
            sys.settrace(None)
        assert [p.name for p in tmp_path.iterdir()] == [path.name], f"interrupt at bytecode {n}"
        assert int(path.read_text()) <= n  # complete: an earlier write or this one
    assert path.read_text() == str(n) and n > 100  # every bytecode was interrupted once, then it finished
