"""Failure flags (studio.pipeline.flags): the rules on hand-made features, and the flags firing on
injected failures in a real run: a dropped camera, a bending pose, a side light for baseline (a), and
a hand below the feet."""

import json
import shutil

import numpy as np
import pytest

from studio.pipeline import flags

METHODS = ["hull", "cnn", "cnn_median_window5", "baseline_a", "baseline_b"]


class _Scene:
    frames = [0, 1]


def marks(feats):
    return {(x["frame"], x["method"]): {f["flag"] for f in x["flags"]}
            for x in flags.flag_frames(_Scene(), feats, METHODS)}


def good(**extra):
    d = {"seeing": 8, "directions": 8, "coverage_min": 0.97, "worst_camera": "cam03", "shape_distance": 2.0,
         "shape_threshold": 9.0, "light_range": None, "root_doubt": None, "theta": [20.0], "g_speed": 0.5,
         "vs_hull": {m: 0.8 for m in METHODS[1:]}}
    return {**d, **extra}


def test_nothing_fires_on_a_good_frame():
    assert marks({0: good(), 1: good()}) == {}


def test_hull_rules_and_their_precedence_over_disagreement():
    m = marks({0: good(seeing=3, directions=3, vs_hull={k: 0.2 for k in METHODS[1:]}),
               1: good(coverage_min=0.6, worst_camera="cam05")})
    assert m[(0, "hull")] == {"few_cameras", "few_directions"}
    assert (0, "cnn") not in m  # an unreliable hull is no evidence against the CNN
    assert m[(1, "hull")] == {"camera_disagrees"}
    why = next(x for x in flags.flag_frames(_Scene(), {1: good(coverage_min=0.6, worst_camera="cam05")}, METHODS))
    assert "cam05" in why["flags"][0]["why"]


def test_monocular_rules_mark_the_right_methods():
    m = marks({0: good(theta=[90.0], g_speed=6.0, root_doubt="a hand", shape_distance=12.0),
               1: good(vs_hull={**{k: 0.8 for k in METHODS[1:]}, "baseline_b": 0.3})})
    assert m[(0, "baseline_a")] == {"theta_side_light", "g_jump", "root_doubt"}
    assert m[(0, "cnn")] == {"g_jump", "root_doubt", "unusual_shape"}
    assert m[(0, "cnn_median_window5")] == {"unusual_shape"}  # smoothed root: no jump, no doubt of its own
    assert m[(1, "baseline_b")] == {"disagrees_with_hull"}


def test_precision_recall_counts_frames():
    summary = {"light_names": ["key"], "methods": ["cnn"], "means": {"key/cnn_vs_truth_iou": 0.5},
               "frames": [{"frame": f, "key/cnn_vs_truth_iou": v, "key/hull_vs_truth_iou": 0.95}
                          for f, v in enumerate([0.3, 0.4, 0.8, 0.9])]}
    flagged = [{"frame": 0, "method": "cnn", "flags": [{"flag": "g_jump", "why": ""}]},
               {"frame": 2, "method": "cnn", "flags": [{"flag": "g_jump", "why": ""}]}]
    pr = flags.precision_recall(summary, flagged)["cnn"]
    assert pr["g_jump"]["precision"] == 0.5 and pr["g_jump"]["recall"] == 0.5
    assert pr["unusual_shape"]["flagged"] == 0 and pr["unusual_shape"]["precision"] is None
    assert flags.precision_recall({**summary, "means": {}}, flagged) == {}  # no truth: nothing to say


@pytest.fixture(scope="module")
def bent(tmp_path_factory):
    """A MakeHuman body bent forward by 90 degrees, 2 frames, 5 cameras, 120x90, with truth."""
    from studio.synth.characters import make_character
    from studio.synth.ring import RingSpec
    from studio.synth.sequence import SequenceSpec, write_sequence

    seq = tmp_path_factory.mktemp("bent") / "seq"
    write_sequence(seq, make_character("makehuman:mh22", pose="bend=90"),
                   SequenceSpec(frames=2, ring=RingSpec(n=5, image_size=(120, 90)), rgb_cameras=()))
    return seq


def side_light(seq, camera="cam00", theta=90.0):
    """A light 3.5 m out and 2.5 m up, ``theta`` degrees round from ``camera`` about the subject."""
    from calib.io import load_calib

    c = load_calib(seq / "calib.json")[camera].center
    g = np.array(json.loads((seq / "truth" / "subject.json").read_text())["frames"][0]["g"])
    az = np.arctan2(c[1] - g[1], c[0] - g[0]) + np.radians(theta)
    return [g[0] + 3.5 * np.cos(az), g[1] + 3.5 * np.sin(az), 2.5]


def test_flags_fire_on_a_dropped_camera_a_bend_and_a_side_light(bent, tmp_path):
    from studio.cli import main

    out = tmp_path / "out"
    light = side_light(bent)
    rc = main(["process", str(bent), "--out", str(out), "--no-render", "--no-report", "--resolution", "48",
               "--hull-cameras", "cam00", "cam01", "cam02", "--lights", *map(str, light)])
    assert rc in (0, None)
    ff = json.loads((out / "scores.json").read_text())["failure_flags"]
    got = {(x["frame"], x["method"]): {f["flag"] for f in x["flags"]} for x in ff["frames"]}
    for f in (0, 1):
        assert "few_cameras" in got[(f, "hull")]              # 3 of the 5 cameras: fewer than 4
        assert "theta_side_light" in got[(f, "baseline_a")]   # theta = 90 degrees
        assert "unusual_shape" in got[(f, "cnn")]             # bent over by 90 degrees


def test_root_doubt_fires_on_a_hand_below_the_feet(bent, tmp_path):
    import cv2

    from studio.pipeline.cnn_stage import cnn_frame
    from studio.pipeline.scene import SceneRequest, build_scene
    from studio.canonical.predict import DEFAULT_WEIGHTS, ShadowPredictor

    seq = tmp_path / "seq"
    shutil.copytree(bent, seq)
    path = seq / "cam00" / "masks" / "000000.png"
    m = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE) > 0
    ys, xs = np.nonzero(m)
    low, h = ys.max(), ys.max() - ys.min()
    hand = (int(xs.max() + 0.25 * h), int(min(m.shape[0] - 3, low + 0.08 * h)))  # beside and below the feet
    img = m.astype(np.uint8) * 255
    cv2.circle(img, hand, max(2, int(0.04 * h)), 255, -1)
    cv2.line(img, (int(xs.max()), int(ys.min() + 0.35 * h)), hand, 255, max(1, int(0.03 * h)))  # its arm
    cv2.imwrite(str(path), img)
    scene = build_scene(SceneRequest(seq_dir=seq))
    pred = cnn_frame(scene, ShadowPredictor(), 0)["cnn"]
    assert flags.input_checks(scene, 0, pred, DEFAULT_WEIGHTS)["root_doubt"]
    assert flags.input_checks(scene, 1, cnn_frame(scene, ShadowPredictor(), 1)["cnn"], DEFAULT_WEIGHTS)["root_doubt"] is None
