"""`studio calib ...` end to end on tiny inputs: files written, --force honoured, errors on one line."""

import json

import cv2
import numpy as np

from calib.io import load_calib
from studio.cli import main


def _par(tmp_path):
    K = "500 0 31.5 0 500 23.5 0 0 1"
    R = "1 0 0 0 1 0 0 0 1"
    p = tmp_path / "toy_par.txt"
    p.write_text(f"2\na.png {K} {R} 0 0 2\nb.png {K} {R} 0.1 0 2\n")
    return p


def test_import_middlebury_then_show(tmp_path, capsys):
    out = tmp_path / "calib.json"
    assert main(["calib", "import", "middlebury", str(_par(tmp_path)), "--image-size", "64", "48",
                 "--out", str(out)]) == 0
    rig = load_calib(out)
    assert rig.names == ["a", "b"] and rig["b"].image_size == (64, 48)
    assert main(["calib", "show", str(out)]) == 0
    assert main(["calib", "import", "middlebury", str(_par(tmp_path)), "--image-size", "64", "48",
                 "--out", str(out)]) == 1  # exists, no --force
    assert "already exists" in capsys.readouterr().err


def test_import_opencv_yml(tmp_path):
    fi = cv2.FileStorage(str(tmp_path / "intri.yml"), cv2.FILE_STORAGE_WRITE)
    fi.write("names", ["c0"])
    fi.write("K_c0", np.array([[400.0, 0, 319.5], [0, 400.0, 239.5], [0, 0, 1]]))
    fi.write("dist_c0", np.zeros((1, 5)))
    fi.release()
    fe = cv2.FileStorage(str(tmp_path / "extri.yml"), cv2.FILE_STORAGE_WRITE)
    fe.write("R_c0", np.zeros((3, 1)))
    fe.write("T_c0", np.array([[0.0], [0.0], [3.0]]))
    fe.release()
    out = tmp_path / "c.json"
    assert main(["calib", "import", "opencv-yml", str(tmp_path / "intri.yml"), str(tmp_path / "extri.yml"),
                 "--image-size", "640", "480", "--out", str(out)]) == 0
    assert json.loads(out.read_text())["cameras"]["c0"]["image_size"] == [640, 480]


def test_bad_input_is_one_line(tmp_path, capsys):
    assert main(["calib", "import", "colmap", str(tmp_path / "missing"), "--out", str(tmp_path / "x.json")]) == 1
    err = capsys.readouterr().err.strip()
    assert "no such COLMAP model folder" in err and len(err.splitlines()) <= 2  # rich may wrap
    assert not (tmp_path / "x.json").exists()


def test_board_image(tmp_path):
    out = tmp_path / "board.png"
    assert main(["calib", "board", str(out), "--dpi", "100"]) == 0
    img = cv2.imread(str(out), cv2.IMREAD_GRAYSCALE)
    ppm = 100 / 0.0254  # board 280 x 200 mm plus a 10 mm margin, at 100 dpi
    assert abs(img.shape[0] - 0.22 * ppm) < 2 and abs(img.shape[1] - 0.30 * ppm) < 2  # rounding
