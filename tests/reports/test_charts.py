import cv2

from reports.charts import pyplot, save_figure


def test_save_figure_writes_a_png_of_the_figure_size(tmp_path):
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(4, 2))
    ax.plot([0, 1], [1, 0])
    path = save_figure(fig, tmp_path / "sub" / "c.png", dpi=50)
    img = cv2.imread(str(path))
    assert img.shape[:2] == (100, 200)
    assert sorted(p.name for p in path.parent.iterdir()) == ["c.png"]


import math

import numpy as np
import pytest

from reports.charts import pareto_chart, pareto_front, series_chart, theta_chart


def _pt(label, t, s, **kw):
    return {"label": label, "group": kw.pop("group", "g"), "seconds_per_frame": t, "score": s, **kw}


def test_pareto_front_excludes_dominated_points():
    pts = [_pt("slow good", 10.0, 0.9), _pt("fast bad", 0.1, 0.5), _pt("dominated", 1.0, 0.4),
           _pt("middle", 1.0, 0.7), _pt("tie worse", 1.0, 0.6), _pt("slower same", 20.0, 0.9),
           _pt("nan", 0.01, math.nan), _pt("none", None, 0.99), _pt("zero time", 0.0, 1.0)]
    assert pareto_front(pts) == [1, 3, 0]  # by increasing time; "slower same" is dominated by "slow good"
    # lower-is-better scores (errors): the front is the fastest and the most accurate
    errs = [_pt("a", 1.0, 5.0), _pt("b", 2.0, 1.0), _pt("c", 3.0, 2.0), _pt("d", 0.5, 5.0)]
    assert pareto_front(errs, higher_is_better=False) == [3, 1]
    assert pareto_front([]) == []
    assert pareto_front([_pt("x", 1, 0.5), _pt("x again", 1, 0.5)]) == [0]


def test_series_and_pareto_and_theta_charts_write_pngs(tmp_path):
    p = series_chart(np.arange(5), {"cnn": [0.5, 0.6, None, 0.4, 0.5], "hull": np.full(5, 0.9)},
                     tmp_path / "iou.png", "IoU", "IoU over frames", ylim=(0, 1))
    assert cv2.imread(str(p)).shape[2] == 3
    with pytest.raises(ValueError, match="3 values for 5 frames"):
        series_chart(np.arange(5), {"x": [1, 2, 3]}, tmp_path / "bad.png", "IoU")
    pts = [_pt("hull 64^3", 0.5, 0.9, group="hull"), _pt("cnn N=128", 0.02, 0.6, group="cnn"),
           _pt("baseline a", 0.01, 0.3, group="baseline"), _pt("cnn sep", 0.05, 0.55, group="cnn"),
           _pt("fast", 0.1, 30.0, group="render", score_name="PSNR to Cycles final (dB)"),
           _pt("cycles preview", 4.0, 28.0, group="render", score_name="PSNR to Cycles final (dB)")]
    one = cv2.imread(str(pareto_chart(pts[:4], tmp_path / "pareto1.png", "speed vs accuracy")))
    two = cv2.imread(str(pareto_chart(pts, tmp_path / "pareto2.png")))
    assert two.shape[1] > 1.8 * one.shape[1]  # one panel per score name
    t = theta_chart(np.arange(5, 180, 10), {"cnn": (np.full(18, 0.5), np.full(18, 0.1))},
                    tmp_path / "theta.png", "Dice @ 0.5", "Dice by theta bin")
    assert t.exists()
