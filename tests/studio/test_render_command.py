"""``studio render sequence`` end to end on a tiny synthetic sequence (64x48, 4 samples)."""

import json

import numpy as np
import pytest

from calib.camera import Camera
from calib.fileio import write_image_atomic, write_json_atomic
from calib.io import Rig, save_calib
from recon.raster import rasterize_silhouette
from studio.bench import standins

pytestmark = pytest.mark.slow


def _sequence(root, frames=2):
    import trimesh

    cam = Camera.look_at([1.2, -5.0, 1.7], [0.6, 0.6, 0.6], image_size=(64, 48), fov_deg=60, name="cam00")
    save_calib(Rig(cameras={"cam00": cam}), root / "calib.json")
    subject = []
    for f in range(frames):
        g = np.array([0.1 * f, 0.0, 0.0])
        v, fc = standins.standing_figure(g, 1.75, facing_deg=-60)
        mask = rasterize_silhouette(v, fc, cam).astype(np.uint8) * 255
        write_image_atomic(root / "cam00" / "masks" / f"{f:06d}.png", mask)
        (root / "truth" / "meshes").mkdir(parents=True, exist_ok=True)
        trimesh.Trimesh(v, fc, process=False).export(root / "truth" / "meshes" / f"{f:06d}.ply")
        subject.append({"frame": f, "g": g.tolist(), "h": 1.75})
    write_json_atomic(root / "truth" / "subject.json", {"frames": subject})
    return cam


def test_render_sequence_cli(tmp_path):
    from studio.cli import main

    seq = tmp_path / "seq"
    _sequence(seq)
    out = tmp_path / "out"
    rc = main(["render", "sequence", str(seq), "-o", str(out), "--lights", "-1.5", "-1.2", "3.5",
               "--canonical", "truth", "--hull", "truth", "--preset", "tiny", "--texture-size", "128",
               "--blend", str(tmp_path / "shot.blend")])
    assert rc == 0
    summary = json.loads((out / "render.json").read_text())
    assert [r["frame"] for r in summary["frames"]] == [0, 1]
    assert summary["image_size"] == [64, 48]
    for rec in summary["frames"]:
        assert all(rec["seconds"][v] > 0 for v in ("none", "hull", "canonical"))
        ious = rec["iou"]["key"]["canonical"]
        assert ious["floor"] >= 0.9, ious
    import cv2

    comp = cv2.imread(str(out / "canonical" / "000000.png"))
    plate = cv2.imread(str(out / "canonical" / "plate" / "000000.png"))
    mask = cv2.imread(str(seq / "cam00" / "masks" / "000000.png"), cv2.IMREAD_GRAYSCALE) > 0
    assert comp.shape == (48, 64, 3)
    assert np.abs(comp.astype(int) - plate).max(axis=2)[mask].mean() > 20  # the subject is composited
    shadow = cv2.imread(str(out / "masks" / "canonical" / "key" / "000000.png"), cv2.IMREAD_GRAYSCALE) > 0
    assert shadow.sum() > 0
    assert (tmp_path / "shot.blend").is_file()


def test_render_sequence_needs_a_light(tmp_path, capsys):
    from studio.cli import main

    seq = tmp_path / "seq"
    _sequence(seq, frames=1)
    assert main(["render", "sequence", str(seq), "-o", str(tmp_path / "o")]) == 1
    assert "give --lights" in capsys.readouterr().err


def test_render_sequence_fast_mode(tmp_path):
    import cv2

    from studio.cli import main

    seq = tmp_path / "seq"
    _sequence(seq, frames=1)
    out = tmp_path / "out"
    assert main(["render", "sequence", str(seq), "-o", str(out), "--lights", "-1.5", "-1.2", "3.5",
                 "--canonical", "truth", "--variants", "none", "canonical", "--preset", "tiny",
                 "--render-mode", "fast"]) == 0
    summary = json.loads((out / "render.json").read_text())
    assert summary["mode"] == "fast" and summary["frames"][0]["seconds"]["canonical"] < 5
    plain = cv2.imread(str(out / "none" / "plate" / "000000.png")).astype(int)
    shadowed = cv2.imread(str(out / "canonical" / "plate" / "000000.png")).astype(int)
    shadow = cv2.imread(str(out / "masks" / "canonical" / "key" / "000000.png"), cv2.IMREAD_GRAYSCALE) > 0
    assert shadow.sum() > 0 and (plain - shadowed).sum(axis=2)[shadow].mean() > 10  # darker where the shadow is
