import json

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from studio.canonical.checkpoint import save_checkpoint  # noqa: E402
from studio.bench.eval_split import markdown_table, score  # noqa: E402
from studio.canonical.model import ModelConfig, build_model  # noqa: E402
from studio.cli import main  # noqa: E402
from studio.synth.dataset import DatasetConfig, generate_dataset  # noqa: E402
from tests.studio.standin import StandInSource  # noqa: E402


def test_score_bins_dice_by_theta():
    ref = np.zeros((4, 8, 8), bool)
    ref[:, 2:6, 2:6] = True
    perfect, empty = ref.astype(float), np.zeros((4, 8, 8))
    r = score({"cnn": perfect, "baseline_a": empty}, ref, np.array([5.0, 15.0, 95.0, 175.0]))
    cnn, base = r["methods"]["cnn"], r["methods"]["baseline_a"]
    assert cnn["summary"]["iou@0.5"]["mean"] == 1.0 and base["summary"]["dice@0.5"]["mean"] == 0.0
    assert len(cnn["theta_bins"]["dice_mean"]) == 18 and cnn["theta_bins"]["count"][9] == 1
    table = markdown_table(r)
    assert "| cnn | 0.000 ± 0.000 | 1.000 ± 0.000" in table and "baseline_a" in table


def test_eval_command_writes_json_table_and_charts(tmp_path):
    cfg = DatasetConfig(n=32, image_size=(96, 72), poses_per_character=2, views_per_pose=4, shard_size=8,
                        test_bodies=("b1",), test_motions=("m2",))
    generate_dataset(tmp_path / "ds", StandInSource(), cfg, n_train=8, n_test=8)
    mcfg = ModelConfig(n=32, n_down=2, latent_kernel=3, base_channels=4, latent_channels=8)
    save_checkpoint(tmp_path / "m.pt", build_model(mcfg), mcfg)
    out = tmp_path / "eval"
    assert main(["eval", str(tmp_path / "m.pt"), str(tmp_path / "ds"), "--out", str(out), "--threads", "1"]) == 0
    result = json.loads((out / "eval.json").read_text())
    assert result["n"] == 8 and set(result["methods"]) == {"cnn", "baseline_a", "baseline_b", "cnn_fallback"}
    entries = {m: r["per_entry"]["iou@0.5"] for m, r in result["methods"].items()}
    assert result["unusual_entries"] == 0 and entries["cnn_fallback"] == entries["cnn"]  # no m.ood.json: no fallback
    for base in ("baseline_a", "baseline_b"):  # real, if poor, baselines
        assert result["methods"][base]["summary"]["iou@0.5"]["mean"] > 0.05
    for name in ("eval.md", "theta_dice.png", "theta_thin.png", "examples.png"):
        assert (out / name).stat().st_size > 100
    bins = result["methods"]["baseline_b"]["theta_bins"]
    assert len(bins["thin_iou_mean"]) == len(bins["dice_mean"]) == 18
    assert main(["eval", str(tmp_path / "m.pt"), str(tmp_path / "ds"), "--out", str(out)]) == 1  # no --force

    from dataclasses import replace

    from studio.canonical.ood import MaskShapeModel

    replace(MaskShapeModel.load(), threshold=1e-3).save(tmp_path / "m.ood.json")  # every mask is unusual
    assert main(["eval", str(tmp_path / "m.pt"), str(tmp_path / "ds"), "--out", str(out), "--threads", "1",
                 "--force"]) == 0
    result = json.loads((out / "eval.json").read_text())
    entries = {m: r["per_entry"]["iou@0.5"] for m, r in result["methods"].items()}
    assert result["unusual_entries"] == 8 and entries["cnn_fallback"] == entries["baseline_b"]
