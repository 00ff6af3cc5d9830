import json

import cv2
import numpy as np
import pytest

from calib.io import load_calib
from calib.plane import Plane
from studio.synth.sequence import subject_truth

TINY = ["--cameras", "2", "--frames", "3", "--size", "64x48", "--samples", "2"]


def _studio(*argv) -> int:
    from studio.cli import main

    return main([str(a) for a in argv])


@pytest.fixture(scope="module")
def seq(tmp_path_factory):
    pytest.importorskip("bpy")
    out = tmp_path_factory.mktemp("synth") / "seq"
    assert _studio("synth", "sequence", out, *TINY) == 0
    return out


def test_files_present_and_loadable(seq):
    import trimesh

    rig = load_calib(seq / "calib.json")
    assert rig.names == ["cam00", "cam01"] and rig.floor is not None
    meta = json.loads((seq / "sequence.json").read_text())
    assert meta["n_frames"] == 3 and meta["cameras"] == rig.names and meta["character"] == "CesiumMan"
    subject = json.loads((seq / "truth" / "subject.json").read_text())
    assert [f["frame"] for f in subject["frames"]] == [0, 1, 2]
    for f in subject["frames"]:
        assert f["g"][2] == 0.0 and 1.3 < f["h"] < 1.7
    for i in range(3):
        name = f"{i:06d}"
        mesh = trimesh.load(seq / "truth" / "meshes" / f"{name}.ply", process=False)
        assert len(mesh.faces) > 1000
        for cam in rig.names:
            mask = cv2.imread(str(seq / cam / "masks" / f"{name}.png"), cv2.IMREAD_UNCHANGED)
            assert mask.shape == (48, 64) and mask.dtype == np.uint8
            assert set(np.unique(mask)) == {0, 255}
        assert (seq / "cam00" / "images" / f"{name}.png").is_file()
    assert not (seq / "cam01" / "images").exists()  # RGB only for the chosen camera


def test_masks_reproject_from_calib_and_truth(seq):
    from studio.synth.consistency import reprojection_iou

    ious = reprojection_iou(seq)
    assert set(ious) == {"cam00", "cam01"}
    for v in ious.values():
        assert len(v) == 3 and v.min() >= 0.99


def test_rgb_shows_the_subject_where_the_mask_is(seq):
    for i in range(3):
        rgb = cv2.imread(str(seq / "cam00" / "images" / f"{i:06d}.png"))
        mask = cv2.imread(str(seq / "cam00" / "masks" / f"{i:06d}.png"), cv2.IMREAD_GRAYSCALE) > 0
        assert rgb.shape == (48, 64, 3)
        inside, outside = rgb[mask].mean(axis=0), rgb[~mask].mean(axis=0)
        assert np.abs(inside - outside).max() > 10


def test_refuses_to_overwrite_without_force(seq, capsys):
    before = (seq / "calib.json").read_bytes()
    assert _studio("synth", "sequence", seq, *TINY) == 1
    assert "already exists" in capsys.readouterr().err
    assert (seq / "calib.json").read_bytes() == before


def test_force_replaces_a_sequence_masks_only(tmp_path):
    pytest.importorskip("bpy")
    out = tmp_path / "seq"
    args = ["synth", "sequence", out, "--cameras", "3", "--frames", "2", "--size", "32x24",
            "--rgb-cameras", "none", "--seed", "1"]
    assert _studio(*args) == 0
    first = load_calib(out / "calib.json")
    assert _studio(*args[:-1], "2", "--force") == 0
    assert not np.allclose(load_calib(out / "calib.json")["cam00"].t, first["cam00"].t)
    assert not (out / "cam00" / "images").exists()
    assert not list(tmp_path.glob(".seq.*"))  # no temporary folders left behind


def test_does_not_replace_a_foreign_folder_even_with_force(tmp_path, capsys):
    (tmp_path / "mine.txt").write_text("keep me")
    assert _studio("synth", "sequence", tmp_path, *TINY, "--force") == 1
    assert "not a sequence" in capsys.readouterr().err
    assert (tmp_path / "mine.txt").read_text() == "keep me"


@pytest.mark.parametrize("extra, message", [(["--size", "64by48"], "--size"),
                                            (["--rgb-cameras", "cam07"], "no camera cam07"),
                                            (["--character", "Nobody"], "not a shipped glTF"),
                                            (["--motion", "Moonwalk"], "no motion")])
def test_bad_options_are_one_line_errors(tmp_path, capsys, extra, message):
    assert _studio("synth", "sequence", tmp_path / "seq", *TINY, *extra) == 1
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "seq").exists()


def test_subject_truth_of_a_box():
    import trimesh

    box = trimesh.creation.box(bounds=[[1.0, -0.2, 0.0], [1.4, 0.2, 1.8]])
    g, h = subject_truth(np.asarray(box.vertices), np.asarray(box.faces), Plane.floor())
    np.testing.assert_allclose(g, [1.2, 0.0, 0.0], atol=0.002)
    assert h == pytest.approx(1.8)


def test_distorted_cameras_reproject_and_render_without_black_corners(tmp_path):
    pytest.importorskip("bpy")
    from studio.synth.consistency import reprojection_iou

    out = tmp_path / "seq"
    assert _studio("synth", "sequence", out, "--cameras", "2", "--frames", "1", "--size", "64x48",
                   "--samples", "2", "--distortion") == 0
    rig = load_calib(out / "calib.json")
    assert all(c.has_distortion for c in rig.cameras.values())
    assert min(v.min() for v in reprojection_iou(out).values()) >= 0.99
    rgb = cv2.imread(str(out / "cam00" / "images" / "000000.png"))
    corners = rgb[[0, 0, -1, -1], [0, -1, 0, -1]]
    assert corners.min() > 20  # the floor or the world, not the unrendered black


def test_ideal_cover_holds_every_distorted_pixel():
    from calib.camera import Camera
    from studio.synth.rgb import ideal_cover

    cam = Camera.look_at([4, 0, 2], [0, 0, 0.9], image_size=(64, 48), dist=[-0.12, 0.02, 0.001, -0.001, 0])
    ideal, offset = ideal_cover(cam)
    assert not ideal.has_distortion and ideal.K[0, 0] == cam.K[0, 0]
    u, v = np.meshgrid(np.arange(64.0), np.arange(48.0))
    distorted = np.stack([u.ravel(), v.ravel()], axis=1)
    p = cam.undistort_pixels(distorted) + offset
    assert ideal.in_image(p).all()
    world = cam.unproject(distorted[::97], 3.0)  # the same rays through both cameras
    np.testing.assert_allclose(ideal.project(world), p[::97], atol=1e-6)


def test_the_sequence_loader_reads_it(seq):
    loader = pytest.importorskip("studio.sequence.loader")
    s = loader.open_sequence(seq)
    assert s.names == ["cam00", "cam01"] and s.frames == [0, 1, 2] and s.fps == 24
    assert s.has_images("cam00") and not s.has_images("cam01")
    assert s.mask("cam01", 2).shape == (48, 64) and s.mask("cam01", 2).any()
    assert s.image("cam00", 1).shape == (48, 64, 3)
    verts, faces = s.truth.mesh(0)
    assert verts.shape[1] == 3 and faces.shape[1] == 3 and s.truth.h(0) > 1.3


def test_makehuman_body_through_the_generic_mesh_renderer(tmp_path, capsys):
    pytest.importorskip("bpy")
    pytest.importorskip("studio.synth.makehuman")
    from studio.synth.consistency import reprojection_iou

    out = tmp_path / "mh"
    assert _studio("synth", "sequence", out, "--character", "makehuman:mh01", "--cameras", "2",
                   "--frames", "2", "--size", "48x36", "--samples", "2") == 0
    meta = json.loads((out / "sequence.json").read_text())
    assert meta["character"] == "makehuman:mh01" and meta["motion"] == "cmu_35_01_walk"
    assert min(v.min() for v in reprojection_iou(out).values()) >= 0.99
    rgb = cv2.imread(str(out / "cam00" / "images" / "000001.png"))
    mask = cv2.imread(str(out / "cam00" / "masks" / "000001.png"), cv2.IMREAD_GRAYSCALE) > 0
    assert mask.any() and np.abs(rgb[mask].mean(axis=0) - rgb[~mask].mean(axis=0)).max() > 10
    assert _studio("synth", "sequence", tmp_path / "x", "--character", "makehuman:zz9") == 1
    assert "no body 'zz9'" in capsys.readouterr().err
