import json

import numpy as np

from calib.fileio import write_json_atomic
from studio.pipeline.render_stage import nested_means


def test_an_iou_over_nothing_is_null_and_left_out_of_the_means(tmp_path):
    nan = float("nan")
    records = [{"iou": {"key": {"canonical": {"floor": 0.8, "wall1": nan}}}},
               {"iou": {"key": {"canonical": {"floor": 0.6, "wall1": nan}}}},
               {"iou": {"key": {"canonical": {"floor": nan, "wall1": nan}}}}]
    means = nested_means(records, "iou")["key"]["canonical"]
    assert np.isclose(means["floor"], 0.7) and means["wall1"] is None
    write_json_atomic(tmp_path / "r.json", {"frames": records, "mean_iou": nested_means(records, "iou")})
    saved = json.loads((tmp_path / "r.json").read_text())
    assert saved["frames"][0]["iou"]["key"]["canonical"]["wall1"] is None
