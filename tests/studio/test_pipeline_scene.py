"""One scene for every stage: any calibration frame and unit, a tilted floor, the hull's cameras."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from calib.errors import InputError
from studio.pipeline.hull_stage import HullConfig
from studio.pipeline.process import ProcessOptions, run_process
from studio.pipeline.scene import SceneRequest, build_scene
from studio.synth.sequence import SequenceSpec, write_sequence

UNITS = {"m": 1.0, "dm": 0.1, "mm": 0.001}


@pytest.fixture(scope="module")
def sequence(tmp_path_factory):
    from studio.synth.characters import make_character
    from studio.synth.ring import RingSpec

    root = tmp_path_factory.mktemp("scene") / "seq"
    spec = SequenceSpec(frames=2, ring=RingSpec(n=6, image_size=(96, 72)), rgb_cameras=())
    write_sequence(root, make_character("CesiumMan"), spec)
    shutil.rmtree(root / "truth")  # the truth stays in the original frame; these copies move the calibration
    return root


@pytest.fixture(scope="module")
def checkpoint():
    """The shipped N = 128 model: fixed weights and fine texels, so that a one-texel change is small."""
    from studio.canonical.predict import DEFAULT_WEIGHTS

    if not DEFAULT_WEIGHTS.is_file():
        pytest.skip("the shipped CNN weights are missing")
    return DEFAULT_WEIGHTS


def _rotation(rng, max_deg=180.0):
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    a = np.radians(rng.uniform(-max_deg, max_deg))
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * K @ K


def moved_copy(src, dst, Q, d, units="m", keep_floor=True):
    """``src`` with calib.json in the frame x_user = Q x / metres_per_unit + d (user units)."""
    shutil.copytree(src, dst)
    calib = json.loads((src / "calib.json").read_text())
    k = 1.0 / UNITS[units]
    for cam in calib["cameras"].values():
        R = np.asarray(cam["R"]) @ Q.T
        cam["R"], cam["t"] = R.tolist(), (k * np.asarray(cam["t"]) - R @ d).tolist()
    floor = calib.pop("floor")
    if keep_floor:
        n = Q @ np.asarray(floor["normal"])
        calib["floor"] = {"normal": n.tolist(), "offset": float(k * floor["offset"] + n @ d)}
    calib["world_up"] = (Q @ np.asarray(calib["world_up"])).tolist() if keep_floor else [0.0, 0.0, 1.0]
    calib["units"] = units
    (dst / "calib.json").write_text(json.dumps(calib))
    return dst


def _run(seq, out, checkpoint, render=True, **scene):
    return run_process(ProcessOptions(scene=SceneRequest(seq_dir=seq, **scene), out=out, checkpoint=checkpoint,
                                      hull=HullConfig(resolution=64), render=render, preset="tiny", samples=2,
                                      report=False))


@pytest.fixture(scope="module")
def reference(sequence, checkpoint, tmp_path_factory):
    """keep_floor -> the run on the calibration's own frame (with its floor, or without it)."""
    cache = {}

    def get(keep_floor: bool):
        if keep_floor not in cache:
            root = tmp_path_factory.mktemp("ref")
            seq = moved_copy(sequence, root / "seq", np.eye(3), np.zeros(3), "m", keep_floor)
            cache[keep_floor] = {**_run(seq, root / "out", checkpoint, render=False), "out": str(root / "out")}
        return cache[keep_floor]
    return get


def _hull_h(out):
    return [r["h"] for r in json.loads((out / "recon" / "subject.json").read_text())["frames"]]


CASES = {  # name: (max rotation in degrees, translation in user units, units, keep the floor)
    "rotated-metres": (180.0, [2.0, -1.0, 0.5], "m", True),
    "decimetres-no-floor": (180.0, [30.0, 5.0, -12.0], "dm", False),
    "millimetres": (0.0, [1500.0, -800.0, 0.0], "mm", True),
    "millimetres-rotated-no-floor": (180.0, [400.0, 2500.0, 1200.0], "mm", False),
}


@pytest.mark.parametrize("case", CASES)
def test_any_world_frame_gives_the_same_scores(case, sequence, checkpoint, reference, tmp_path):
    deg, d, units, keep_floor = CASES[case]
    Q = _rotation(np.random.default_rng(len(case)), deg)
    seq = moved_copy(sequence, tmp_path / "seq", Q, np.asarray(d, float), units, keep_floor)
    out = tmp_path / "out"
    summary = _run(seq, out, checkpoint)
    ref = reference(keep_floor)
    # the same canonical IoUs: the mean within 0.005, each frame within 0.01 (the hull's voxel grid is
    # axis-aligned in the internal world, so a rotated calibration voxelises the body a little differently)
    assert summary["means"]["key/cnn_vs_hull_iou"] == pytest.approx(ref["means"]["key/cnn_vs_hull_iou"], abs=0.005)
    for ref_row, row in zip(ref["frames"], summary["frames"]):
        assert row["key/cnn_vs_hull_iou"] == pytest.approx(ref_row["key/cnn_vs_hull_iou"], abs=0.01)
    ref_h = _hull_h(Path(ref["out"]))
    assert np.allclose(_hull_h(out), ref_h, rtol=0.01)  # h in metres whatever the unit
    scene = json.loads((out / "scene.json").read_text())
    assert scene["units"] == units and scene["floor_estimated"] == (not keep_floor)
    # meshes are written back in the calibration's frame and unit
    from calib.similarity import Similarity
    from recon.mesh import read_ply

    mesh = read_ply(out / "recon" / "meshes" / "000000.ply")
    z = Similarity.from_dict(scene["world_from_user"]).points(mesh.vertices)[:, 2]
    assert z.max() == pytest.approx(_hull_h(out)[0], abs=1e-3) and abs(z.min()) < 0.05
    # the shadow lands on the floor in the renders (scene-space masks of the hull's shadow)
    import cv2

    mask = cv2.imread(str(out / "render" / "masks" / "hull" / "key" / "000000.png"), cv2.IMREAD_GRAYSCALE)
    assert (mask > 0).sum() > 20
    render = json.loads((out / "render" / "render.json").read_text())
    assert render["mean_iou"]["key"]["canonical"]["floor"] is not None


def test_tilted_floor_gobo_lies_on_the_cnn_plane(sequence, checkpoint, tmp_path):
    """With a tilted floor in calib.json, the gobo quad Blender renders casts exactly the CNN's texture."""
    import bpy

    Q = _rotation(np.random.default_rng(7), 25.0)
    seq = moved_copy(sequence, tmp_path / "seq", Q, np.array([0.3, -0.4, 0.8]))
    out = tmp_path / "out"
    _run(seq, out, checkpoint, frames=[1])
    from calib.similarity import Similarity
    from calib.virtual import CanonicalFrame
    from studio.render.gobo import QUAD

    entry = json.loads((out / "cnn" / "frames.json").read_text())["frames"][-1]
    assert entry["fallback"] is None  # the CNN's own shadows: no shape statistics beside the test checkpoint
    plane = entry["planes"]["key"]
    frame = CanonicalFrame.from_dict(plane)  # the user's (tilted) frame
    to_world = Similarity.from_dict(json.loads((out / "scene.json").read_text())["world_from_user"])
    M = np.array(bpy.data.objects["gobo_key"].matrix_world)
    corners = to_world.inverse().points((np.c_[QUAD, np.ones(4)] @ M.T)[:, :3])
    cam = frame.camera(plane["eye"])
    n = frame.n
    assert np.allclose(cam.project(corners), [[-0.5, -0.5], [n - 0.5, -0.5], [n - 0.5, n - 0.5], [-0.5, n - 0.5]],
                       atol=1e-6)
    assert not np.allclose(frame.up, [0, 0, 1])  # the plane is the tilted world's, not a default Z up


def test_hull_cameras(sequence):
    scene = build_scene(SceneRequest(seq_dir=sequence, camera="cam02", hull_cameras=["all-but-mono"]))
    assert scene.mono == "cam02" and "cam02" not in scene.hull_cameras and len(scene.hull_cameras) == 5
    assert build_scene(SceneRequest(seq_dir=sequence, hull_cameras=["cam01", "cam03"])).hull_cameras == ["cam01", "cam03"]
    with pytest.raises(InputError, match="at least 2 cameras"):
        build_scene(SceneRequest(seq_dir=sequence, hull_cameras=["cam01"]))
    with pytest.raises(InputError, match="cam99"):
        build_scene(SceneRequest(seq_dir=sequence, hull_cameras=["cam01", "cam99"]))


def test_skewed_lens_is_refused_before_any_stage(sequence, checkpoint, tmp_path):
    seq = tmp_path / "seq"
    shutil.copytree(sequence, seq)
    calib = json.loads((seq / "calib.json").read_text())
    calib["cameras"]["cam00"]["K"][0][1] = -1.47
    (seq / "calib.json").write_text(json.dumps(calib))
    with pytest.raises(InputError, match="skew"):
        _run(seq, tmp_path / "out", checkpoint)
    assert not (tmp_path / "out" / "recon").exists()


def test_render_sequence_reads_process_outputs_in_the_users_frame(sequence, checkpoint, tmp_path):
    """`studio render sequence` on process's cnn/ and meshes/ of a millimetre, rotated calibration
    puts the same shadows in the same places as process's own render stage."""
    from studio.cli import main

    seq = moved_copy(sequence, tmp_path / "seq", _rotation(np.random.default_rng(3), 40.0),
                     np.array([250.0, -100.0, 40.0]), "mm", True)
    out = tmp_path / "out"
    _run(seq, out, checkpoint, frames=[0])
    light = json.loads((out / "scene.json").read_text())["lights"][0]["position_user"]
    again = tmp_path / "again"
    assert main(["render", "sequence", str(seq), "-o", str(again), "--lights", *map(str, light),
                 "--canonical", str(out / "cnn"), "--hull", str(out / "recon" / "meshes"),
                 "--frames", "0", "--preset", "tiny", "--samples", "2", "--no-masks"]) == 0
    import cv2

    plain = cv2.imread(str(out / "render" / "none" / "plate" / "000000.png")).astype(int)
    for variant in ("hull", "canonical"):
        a = cv2.imread(str(out / "render" / variant / "plate" / "000000.png")).astype(int)
        b = cv2.imread(str(again / variant / "plate" / "000000.png")).astype(int)
        shadow = np.abs(a - plain).mean()  # how much the shadow changes the image
        assert shadow > 1.0 and np.abs(a - b).mean() < 0.1 * shadow, variant


def test_real_capture_in_its_own_frame_without_a_floor(shared_assets, tmp_path):
    """The Middlebury dino ring: its calibration is Y up with no floor. The scene finds the floor
    from the cameras and the hull, and the hull stands on it at the dino's height."""
    from calib.importers.middlebury import load_middlebury_par
    from calib.io import save_calib
    from calib.fileio import write_image_atomic
    from studio.pipeline.hull_stage import run_hull_stage
    from tests.recon.test_dino import dino_silhouette

    d = shared_assets / "multiview" / "dinoSparseRing"
    good = [s.strip().removesuffix(".png") for s in (d / "dinoSR_good_silhouette_images.txt").read_text().split()]
    seq = tmp_path / "dino"
    save_calib(load_middlebury_par(d / "dinoSR_par.txt").subset(good), seq / "calib.json")
    for n in good:
        write_image_atomic(seq / n / "masks" / "000000.png", dino_silhouette(d / f"{n}.png").astype("uint8") * 255)
    scene = build_scene(SceneRequest(seq_dir=seq, outside="carve"))
    floor = scene.to_dict()["floor_user"]
    assert scene.floor_estimated and abs(floor["normal"][1]) > 0.99  # Y up, found from the ring
    hull = run_hull_stage(scene, HullConfig(resolution=64, outside="carve")).frames[0]
    assert 0.07 < hull.h < 0.11 and abs(hull.mesh.vertices[:, 2].min()) < 0.005
