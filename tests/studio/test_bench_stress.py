"""studio stress end to end on the tiny synthetic sequence (an untrained CNN: only the hull and the
analytic baselines' behaviour is asserted)."""

import json

import pytest

from studio.bench.stress.report import below
from studio.bench.stress.sweeps import all_sweeps, choose


@pytest.fixture(scope="module")
def stress_run(tiny_synthetic, tmp_path_factory):
    from studio.cli import main

    seq, ckpt = tiny_synthetic
    out = tmp_path_factory.mktemp("stress") / "out"
    rc = main(["stress", str(seq), "--out", str(out), "--quick", "--checkpoint", str(ckpt), "--frames", "2",
               "--resolution", "32", "--workers", "1", "--sweeps", "erode", "theta", "rotation_all"])
    assert rc in (0, None)
    return out, json.loads((out / "stress.json").read_text())


def level(doc, sweep, label):
    s = next(s for s in doc["sweeps"] if s["name"] == sweep)
    return next(lv for lv in s["levels"] if lv["label"] == label)["methods"]


def test_outputs(stress_run):
    out, doc = stress_run
    for name in ("erode", "theta", "rotation_all"):
        assert (out / "charts" / f"{name}.png").stat().st_size > 1000
    assert "| erode | hull |" in (out / "failures.md").read_text()
    html = (out / "report.html").read_text()
    assert 'id="stability"' in html and "charts/theta.png" in html
    assert doc["reference"] == "truth" and len(doc["frames"]) == 2
    assert {r["sweep"] for r in doc["failures"]} == {"erode", "theta", "rotation_all"}


def test_the_hull_degrades_with_erosion_and_rotation(stress_run):
    _, doc = stress_run
    assert level(doc, "erode", "erode 5 px")["hull"]["iou"] < level(doc, "erode", "clean")["hull"]["iou"] - 0.1
    assert level(doc, "rotation_all", "rotated 2 deg (all)")["hull"]["iou"] < level(doc, "rotation_all", "clean")["hull"]["iou"]


def test_baseline_a_collapses_with_a_side_light(stress_run):
    _, doc = stress_run
    assert level(doc, "theta", "theta 90 deg")["baseline_a"]["iou"] < level(doc, "theta", "theta 10 deg")["baseline_a"]["iou"] - 0.3


def test_an_existing_folder_needs_force(stress_run, tiny_synthetic, capsys):
    from studio.cli import main

    out, _ = stress_run
    seq, ckpt = tiny_synthetic
    rc = main(["stress", str(seq), "--out", str(out), "--quick", "--checkpoint", str(ckpt), "--sweeps", "erode"])
    assert rc != 0 and "already exists" in capsys.readouterr().err


def test_below_lists_runs_of_levels():
    sweep = {"categorical": False, "levels": [{"x": x, "label": str(x), "methods": {"m": {"iou": v}}}
                                              for x, v in [(0, 0.9), (1, 0.6), (2, 0.4), (3, 0.8), (4, None)]]}
    assert below(sweep, "m", 0.7) == "1 to 2"  # an undefined level is no failure
    assert below(sweep, "m", 0.5) == "2"
    assert below(sweep, "m", 0.1) == "-"


def test_choose_sweeps_by_name_and_group():
    sweeps = all_sweeps(8, quick=True)
    assert [s.name for s in choose(sweeps, ["light"])] == ["theta", "elevation", "distance"]
    with pytest.raises(Exception, match="no sweep 'nope'"):
        choose(sweeps, ["nope"])
