import math
import re

import numpy as np
import pytest

from reports.html import UNDEFINED, render_report, write_report


def _context(tmp_path):
    return {
        "title": "CesiumMan <walk>",
        "summary": {"sequence": "seq & co", "cameras": ["cam0", "cam1"], "lights": 2, "frames": 3},
        "settings": {"temporal": "ema:alpha=0.5", "render": "fast"},
        "stage_times": {"hull": 3.0, "cnn": 0.6},
        "n_frames": 3,
        "charts": ["charts/iou.png", {"src": tmp_path / "charts" / "pareto.png", "caption": "speed <vs> accuracy"}],
        "videos": [{"src": "video/side_by_side.mp4", "caption": "side by side"}],
        "table": {"columns": ["frame", "light", "cnn_iou", "hull_iou", "note"],
                  "rows": [{"frame": 0, "light": 0, "cnn_iou": 0.51234, "hull_iou": np.float64(0.9), "note": "<b>x</b>"},
                           {"frame": 1, "light": 0, "cnn_iou": math.nan, "hull_iou": None},
                           {"frame": np.int64(2), "light": 0, "cnn_iou": np.float32(0.25), "hull_iou": 1.0,
                            "ignored": 5}]},
        "flags": ["floor estimated <10th percentile>"],
        "where": {"helps": [{"frame": 4, "text": "EMA removes the jump"}], "lags": [{"frame": 9, "text": "turn & lag"}]},
    }


def test_report_has_every_section_and_escapes_text(tmp_path):
    html = write_report(tmp_path, _context(tmp_path)).read_text(encoding="utf-8")
    assert (tmp_path / "report.html").exists() and sorted(p.name for p in tmp_path.iterdir()) == ["report.html"]
    for sec in ("summary", "charts", "videos", "frames", "flags", "where"):
        assert f'<section id="{sec}">' in html
    assert "<title>CesiumMan &lt;walk&gt;</title>" in html
    assert "<dd>seq &amp; co</dd>" in html and "<dd>cam0, cam1</dd>" in html
    assert "<dd>ema:alpha=0.5</dd>" in html
    assert re.search(r"<td class=\"text\">hull</td><td>3.00</td><td>1.000</td>", html)
    assert '<img src="charts/iou.png"' in html and '<img src="charts/pareto.png"' in html  # made relative
    assert "speed &lt;vs&gt; accuracy" in html
    assert '<source src="video/side_by_side.mp4" type="video/mp4">' in html and "<video controls" in html
    assert "&lt;b&gt;x&lt;/b&gt;" in html and "<b>x</b>" not in html
    assert "floor estimated &lt;10th percentile&gt;" in html
    assert "frame 4: EMA removes the jump" in html and "frame 9: turn &amp; lag" in html
    assert "Where it helps" in html and "Where it lags" in html
    # no network: no http(s) links, no external scripts or stylesheets
    assert "http://" not in html and "https://" not in html and "<link" not in html
    assert not re.search(r"<script[^>]+src=", html)


def test_per_frame_table_cells(tmp_path):
    html = render_report(tmp_path, _context(tmp_path))
    table = html[html.index('<table class="per-frame">'):]
    table = table[:table.index("</table>")]
    head = re.findall(r"<th[^>]*>([^<]*)</th>", table)
    assert head == ["frame", "light", "cnn_iou", "hull_iou", "note"]  # the given order; "ignored" left out
    rows = [re.findall(r"<td[^>]*>([^<]*)</td>", r) for r in re.findall(r"<tr>(.*?)</tr>", table)[1:]]
    assert rows[0] == ["0", "0", "0.512", "0.900", "&lt;b&gt;x&lt;/b&gt;"]
    assert rows[1] == ["1", "0", UNDEFINED, UNDEFINED, UNDEFINED]  # NaN, None and a missing key
    assert rows[2] == ["2", "0", "0.250", "1.000", UNDEFINED]
    assert 'class="undefined"' in table
    assert "both masks were empty" in html


def test_optional_sections_are_left_out(tmp_path):
    html = render_report(tmp_path, {"summary": {"sequence": "s"}})
    assert '<section id="summary">' in html
    for sec in ("charts", "videos", "frames", "flags", "where"):
        assert f'<section id="{sec}">' not in html
    assert "<title>studio report</title>" in html


@pytest.mark.parametrize("src", ["https://cdn.example.com/x.png", "../x.png", "/elsewhere/x.png", "//host/x.png"])
def test_links_must_stay_in_the_folder(tmp_path, src):
    with pytest.raises(ValueError):
        render_report(tmp_path, {"charts": [src]})
    assert not (tmp_path / "report.html").exists()


def test_spaces_in_names_are_quoted(tmp_path):
    assert '<img src="my%20charts/a%20b.png"' in render_report(tmp_path, {"charts": ["my charts/a b.png"]})
