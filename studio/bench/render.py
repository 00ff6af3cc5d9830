"""The render bench (``studio bench render``): preview render time per frame, per-frame update
vs full rebuild, and superposition vs shadow linking for two lights. Writes JSON and a bar chart."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from calib.camera import Camera
from calib.fileio import check_writable, write_json_atomic
from calib.virtual import CanonicalFrame
from recon.shadow import canonical_shadow
from reports.charts import pyplot, save_figure
from studio.bench import standins
from studio.console import info, progress
from studio.render.layout import default_layout
from studio.render.lights import LightSpec
from studio.render.scene import ShadowScene


def _inputs(frames: int, lights, n: int = 128):
    """Per frame: (canonical frame, light name -> (N, N) bool canonical shadow, (vertices, faces))
    of the stand-in figure walking and turning."""
    out = []
    for i in range(frames):
        g = np.array([0.15 * i, 0.05 * i, 0.0])
        fr = CanonicalFrame(g, 1.75, n=n)
        v, f = standins.standing_figure(g, 1.75, facing_deg=-60 + 10 * i)
        out.append((fr, {s.name: canonical_shadow(v, f, fr, s.L) for s in lights}, (v, f)))
    return out


def run_bench_render(cfg) -> dict:
    """Time the preview renders ``cfg`` (:class:`studio.commands.bench_render.BenchRenderConfig`)
    asks for; write ``cfg.out`` (JSON) and the chart beside it; return the timings."""
    check_writable(cfg.out, cfg.force)
    key = LightSpec(position=(-1.5, -1.2, 3.5), name="key")
    fill = LightSpec(position=(2.0, -2.5, 3.0), name="fill")
    cam = Camera.look_at([1.2, -5.0, 1.7], [0.6, 0.6, 0.6], image_size=(cfg.width, cfg.width * 3 // 4), fov_deg=60)
    layout = default_layout(np.zeros(3), 1.75, key.L, cam.center)
    make = lambda lights, ml="superpose": ShadowScene(cam, layout, lights, samples=cfg.samples, denoise=True,
                                                      multi_light=ml)
    res = {"width": cfg.width, "height": cam.height, "samples": cfg.samples, "denoise": True, "frames": cfg.frames}
    data = _inputs(cfg.frames, [key, fill])
    t0 = time.perf_counter()
    ss = make([key])
    build = time.perf_counter() - t0
    upd, rebuild, warm, rend = [], [], [], {v: [] for v in ("none", "hull", "canonical")}
    for fr, tex, hull in progress(data, total=len(data), description="one light, updated per frame"):
        t = time.perf_counter()
        ss.set_frame(fr, {"key": tex["key"]}, hull)
        upd.append(time.perf_counter() - t)
        for v in rend:
            rend[v].append(ss.render(v)[1])
        warm.append(upd[-1] + rend["canonical"][-1])
    for fr, tex, hull in progress(data, total=len(data), description="one light, rebuilt per frame"):
        t = time.perf_counter()
        fresh = make([key])  # (a new scene replaces the old one: one ShadowScene at a time)
        fresh.set_frame(fr, {"key": tex["key"]}, hull)
        fresh.render("canonical")
        rebuild.append(time.perf_counter() - t)
    res["one_light"] = {"build_seconds": build, "update_seconds_mean": float(np.mean(upd)),
                        "render_seconds_mean": {v: float(np.mean(t)) for v, t in rend.items()},
                        "update_and_render_seconds_mean": float(np.mean(warm)),
                        "rebuild_and_render_seconds_mean": float(np.mean(rebuild))}
    for mode in ("superpose", "link"):
        ss = make([key, fill], mode)
        times = []
        for fr, tex, hull in progress(data, total=len(data), description=f"two lights, {mode}"):
            ss.set_frame(fr, tex, hull)
            times.append(ss.render("canonical")[1])
        res[f"two_lights_{mode}_seconds_mean"] = float(np.mean(times))
    write_json_atomic(cfg.out, res, force=True)
    _chart(res, cfg.out.with_suffix(".png"))
    info(f"bench render: {res}")
    return res


def _chart(res: dict, path: Path) -> None:
    plt = pyplot()
    one = res["one_light"]
    labels = ["render none", "render hull", "render canonical", "update+render", "rebuild+render",
              "2 lights superpose", "2 lights link"]
    vals = [one["render_seconds_mean"]["none"], one["render_seconds_mean"]["hull"],
            one["render_seconds_mean"]["canonical"], one["update_and_render_seconds_mean"],
            one["rebuild_and_render_seconds_mean"], res["two_lights_superpose_seconds_mean"],
            res["two_lights_link_seconds_mean"]]
    fig, ax = plt.subplots(figsize=(8, 3.5))
    ax.barh(labels, vals, color="#4a78a8")
    for i, v in enumerate(vals):
        ax.text(v, i, f" {v:.2f} s", va="center")
    ax.set_xlabel(f"seconds per frame ({res['width']}x{res['height']}, {res['samples']} spp, denoised, CPU)")
    ax.invert_yaxis()
    fig.tight_layout()
    save_figure(fig, path, dpi=100)
