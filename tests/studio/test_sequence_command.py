"""``studio sequence check``: a summary table for a good folder, one error line for a bad one."""

import numpy as np

from studio.cli import main
from tests.studio.sequence_helpers import SIZE, make_sequence, write_png


def test_check_prints_the_summary(tmp_path, capsys):
    make_sequence(tmp_path, truth=True, meta={"fps": 24})
    write_png(tmp_path / "cam01" / "masks" / "000001.png", np.zeros((SIZE[1], SIZE[0]), np.uint8))
    assert main(["sequence", "check", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    rows = {line.split()[1]: line for line in out.splitlines() if "cam0" in line}
    assert set(rows) == {"cam00", "cam01", "cam02"}
    assert "32x24" in rows["cam00"] and "png" in rows["cam00"]
    assert "1 (000001)" in rows["cam01"] and "1 (" not in rows["cam00"]
    assert "3 cameras, frames 0-2 (3), 24 fps, valid frames: 2, truth: 3 frames (box, slide)" in out


def test_check_quick_and_selection(tmp_path, capsys):
    make_sequence(tmp_path, images=False)
    assert main(["sequence", "check", str(tmp_path), "--quick", "--select", "cam02"]) == 0
    out = capsys.readouterr().out
    assert "1 camera, frames 0-2 (3), 30 fps, valid frames: not checked, truth: none" in out
    assert "cam00" not in out and "not checked" in out


def test_check_bad_folder_is_one_error_line(tmp_path, capsys):
    make_sequence(tmp_path)
    (tmp_path / "cam00" / "masks" / "000000.png").unlink()
    assert main(["sequence", "check", str(tmp_path), "--cameras", str(tmp_path / "calib.json")]) == 1
    err = capsys.readouterr().err
    assert err.strip().startswith("error: ") and "camera 'cam00' is missing frame 000000" in err
    assert "Traceback" not in err
