"""report.html in headless Chromium: the charts load and the video plays (a duration, a decoded frame).

The page's own inline script sets ``<body data-media>`` to "ok" once every image has
``naturalWidth > 0`` and every video has fired ``loadeddata`` with a finite duration > 0;
Chromium's ``--dump-dom`` prints the DOM after the page's scripts ran. Needs Debian's
``chromium`` (setup.sh installs it); skipped where it is missing, except under
``STUDIO_REQUIRE_CHROMIUM=1`` (.ci/run), where it fails instead.
"""

import os
import re
import shutil
import subprocess

import numpy as np
import pytest

from reports.charts import pyplot, save_figure
from reports.html import write_report
from reports.video import panel_strip, video_frame_count, write_video

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def _need_chromium():
    if CHROMIUM:
        return
    if os.environ.get("STUDIO_REQUIRE_CHROMIUM"):
        pytest.fail("chromium is not installed but STUDIO_REQUIRE_CHROMIUM is set (run setup.sh)")
    pytest.skip("headless Chromium not installed (Debian: apt-get install chromium; setup.sh does it)")


def dump_dom(html_path, profile, budget_ms: int) -> str:
    """The DOM of ``html_path`` after its scripts ran, from headless Chromium, offline."""
    cmd = [CHROMIUM, "--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           "--disable-extensions", "--no-first-run", "--no-default-browser-check", "--mute-audio",
           f"--user-data-dir={profile}", f"--virtual-time-budget={budget_ms}", "--dump-dom",
           html_path.resolve().as_uri()]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, f"chromium exited {r.returncode}: {r.stderr[-2000:]}"
    return r.stdout


def media_state(dom: str) -> str:
    m = re.search(r'<body[^>]*\bdata-media="([^"]*)"', dom)
    assert m, f"no <body data-media> in the dumped DOM: {dom[:500]}"
    return m.group(1)


def _chart(path, k):
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(3, 2))
    ax.plot([0, 1, 2], [k, 1 - k, k])
    return save_figure(fig, path, dpi=60)


def _make_report(out, video_name="side_by_side.mp4", frames=6):
    _chart(out / "charts" / "iou.png", 0.2)
    _chart(out / "charts" / "flicker.png", 0.7)
    strips = []
    for f in range(frames):
        a = np.zeros((48, 64), bool)
        a[10:40, 5 + 4 * f:25 + 4 * f] = True
        strips.append(panel_strip([a], None, corner=f"frame {f}"))
    write_video(out / "video" / video_name, [s[:48, :64] for s in strips], fps=12)
    assert video_frame_count(out / "video" / video_name) == frames
    return write_report(out, {"summary": {"sequence": "tiny"}, "charts": ["charts/iou.png", "charts/flicker.png"],
                              "videos": [f"video/{video_name}"],
                              "table": {"rows": [{"frame": f, "cnn_iou": 0.5} for f in range(frames)]}})


def _load(html, tmp_path):
    state = "pending"
    for budget in (5000, 30000):  # media decoding on a busy machine may need more than the first budget
        dom = dump_dom(html, tmp_path / f"profile{budget}", budget)
        state = media_state(dom)
        if state != "pending":
            break
    return state, dom


def test_report_opens_in_chromium_with_charts_and_a_playable_video(tmp_path):
    _need_chromium()
    html = _make_report(tmp_path / "out")
    state, dom = _load(html, tmp_path)
    assert state == "ok", f"media did not load in Chromium: {state}"
    durations = [float(d) for d in re.findall(r'<video[^>]*\bdata-duration="([^"]+)"', dom)]
    assert durations == [pytest.approx(0.5, abs=0.05)]  # 6 frames at 12 fps


def test_the_check_catches_a_missing_chart_and_an_unplayable_video(tmp_path):
    _need_chromium()
    out = tmp_path / "out"
    html = _make_report(out)
    (out / "charts" / "flicker.png").unlink()
    (out / "video" / "side_by_side.mp4").write_bytes(b"\0" * 4096)
    state, _ = _load(html, tmp_path)
    assert state.startswith("error:") and "charts/flicker.png" in state and "video/side_by_side.mp4" in state
