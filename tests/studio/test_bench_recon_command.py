"""``studio bench recon-accuracy`` end to end at toy size: a ring per camera count, JSON and chart."""

import json

from studio.cli import main


def test_recon_accuracy_scores_each_ring(tmp_path):
    out = tmp_path / "acc.json"
    args = ["bench", "recon-accuracy", "--out", str(out), "--characters", "makehuman:mh00:cmu_08_05_walk",
            "--frames", "2", "--cameras", "4", "6", "--resolution", "40", "--lights", "2", "--size", "96x72",
            "--texture-size", "48", "--keep", str(tmp_path / "seqs"), "--ring-seeds", "0", "1"]
    assert main(args) == 0
    doc = json.loads(out.read_text())
    assert out.with_suffix(".png").stat().st_size > 0
    assert (tmp_path / "acc_examples.png").stat().st_size > 0  # overlays at the middle count, 6
    assert [(r["cameras"], r["ring_seed"]) for r in doc["results"]] == [(4, 0), (4, 1), (6, 0), (6, 1)]
    assert doc["layout"] == "staggered" and doc["subvoxel"] is True
    for r in doc["results"]:
        assert r["frames"] == 2 and r["lights"] == 4
        assert 0.3 < r["shadow_iou_mean"] <= 1.0 and r["shadow_missed_mean"] < 0.2
    summary = doc["summary_over_rings"]
    assert [(s["cameras"], s["rings"]) for s in summary] == [(4, 2), (6, 2)]
    iou = [r["shadow_iou_mean"] for r in doc["results"][:2]]
    assert summary[0]["shadow_iou_mean"]["mean"] == sum(iou) / 2
    assert summary[0]["shadow_iou_mean"]["min"] == min(iou)
    # four rings, each kept for reuse
    assert sorted(p.name for p in (tmp_path / "seqs").iterdir()) == [
        f"makehuman_mh00_cmu_08_05_walk_staggered{n}{s}" for n in (4, 6) for s in ("", "_ring1")]
