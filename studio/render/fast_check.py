"""Measuring the fast renders against Cycles (docs/render/fast.md).

:func:`compare_fast_to_cycles` times :class:`studio.render.fast.FastRenderer` and a Cycles
preview per frame and variant, and scores both against a many-sample Cycles render of
the same frame: PSNR over the receiver pixels outside the subject's mask, on the plates
as the render stage writes them (distorted into the real camera). The bench that runs it on a
``studio process`` output is :mod:`studio.bench.render_fast`.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from calib.camera import Camera
from studio.render.blender_camera import distort_render
from studio.render.cycles import to_srgb8
from studio.render.fast import FastRenderer, pinhole
from studio.render.layout import Layout, receivers
from studio.render.lights import LightSpec
from studio.render.presets import Quality, quality
from studio.render.scene import ShadowScene
from studio.render.shadow_masks import cast_receivers


def psnr(a, b, where) -> float:
    """PSNR in dB of (H, W, 3) images in [0, 1] (clipped) over the (H, W) bool ``where``."""
    x = np.clip(np.asarray(a, float), 0, 1)[where]
    y = np.clip(np.asarray(b, float), 0, 1)[where]
    mse = float(np.mean((x - y) ** 2))
    return float("inf") if mse == 0 else float(10 * np.log10(1.0 / mse))


def _scores(img, ref, where) -> dict:
    return {"psnr_linear": psnr(img, ref, where),
            "psnr_srgb": psnr(to_srgb8(img) / 255.0, to_srgb8(ref) / 255.0, where)}


def compare_fast_to_cycles(camera: Camera, layout: Layout, lights: list[LightSpec], casters: dict,
                           masks: dict, *, variants=("hull", "canonical"), preview: Quality | None = None,
                           reference_samples: int = 256, static_samples: int | None = None,
                           supersample=(1, 4), indirect=("none", "bounce"), light_samples: int = 16, repeats: int = 5,
                           dilate_px: int = 2) -> dict:
    """Time the fast render (each of ``supersample`` x ``indirect``, keys ``fast_ss<n>_<indirect>``) and a Cycles ``preview`` per frame and variant;
    PSNR of each against a ``reference_samples`` Cycles render (denoised) of the same frame.

    ``casters``: frame -> {"hull": (V, F), "canonical": (CanonicalFrame, {light: texture})}; ``masks``:
    frame -> (H, W) mask of the subject at the camera's size (left out of the PSNR, grown by
    ``dilate_px``). Returns a dict (per frame and variant, and means; see docs/render/fast.md).
    """
    import cv2

    preview = preview or quality("preview")
    # fixed light powers (those of the first frame), so that every render sees the same lights
    c0 = casters[min(casters)]["canonical"][0].center
    lights = [l if l.power is not None else replace(l, power=l.watts(c0)) for l in lights]
    supersample = tuple(int(s) for s in np.atleast_1d(supersample))
    indirect = tuple(indirect)
    frames = sorted(casters)
    out: dict = {"image_size": list(camera.image_size), "preview": vars(preview),
                 "reference_samples": reference_samples, "frames": frames, "variants": list(variants),
                 "light_samples": light_samples}
    # fast: one build (Cycles static renders) per camera / layout / lights; the ray sets per supersample
    t0 = time.perf_counter()
    first = FastRenderer(camera, layout, lights, preview, static_samples=static_samples,
                         supersample=supersample[0], light_samples=light_samples, indirect=indirect[0])
    static = (first.full, first.direct)
    fast = {}
    for n in supersample:
        for ind in indirect:
            fast[f"fast_ss{n}_{ind}"] = first if (n, ind) == (supersample[0], indirect[0]) else FastRenderer(
                camera, layout, lights, preview, static=static, supersample=n, light_samples=light_samples,
                indirect=ind)
    out["fast_build_seconds"] = {"total": time.perf_counter() - t0, "cycles": first.build_seconds["cycles"],
                                 **{f"rays_ss{n}": fr.build_seconds["rays"] for n, fr in
                                    ((n, fast[f"fast_ss{n}_{indirect[0]}"]) for n in supersample)}}
    out["static_samples"] = first.static_samples
    fast_imgs, fast_secs = {}, {}
    for n, fr in fast.items():
        for f in frames:
            for v in variants:
                frame, tex = casters[f]["canonical"] if v != "hull" else (None, None)
                fr.set_frame(frame, tex, casters[f]["hull"] if v == "hull" else None)
                times = []
                for _ in range(repeats):
                    img, sec = fr.render(v)
                    times.append(sec)
                fast_imgs[n, f, v] = img
                fast_secs[n, f, v] = float(np.median(times))
    # Cycles: the preview and the reference of every frame and variant, in one scene
    ss = ShadowScene(pinhole(camera), layout, lights, samples=preview.samples, denoise=preview.denoise)
    cyc, ref = {}, {}
    for f in frames:
        for v in variants:
            frame, tex = casters[f]["canonical"] if v != "hull" else (None, None)
            ss.set_frame(frame, tex, casters[f]["hull"] if v == "hull" else None)
            ss.set_quality(samples=preview.samples, denoise=preview.denoise)
            img, sec = ss.render(v)
            cyc[f, v] = (img[..., :3], sec)
            ss.set_quality(samples=reference_samples, denoise=True)
            img, sec = ss.render(v)
            ref[f, v] = (img[..., :3], sec)
    # scores on the plates as the stage writes them (distorted), receivers outside the subject
    hits = cast_receivers(camera, receivers(layout))
    kernel = np.ones((2 * dilate_px + 1,) * 2, np.uint8)
    rows = []
    for f in frames:
        subject = cv2.dilate((np.asarray(masks[f]) > 0).astype(np.uint8), kernel) > 0
        where = hits.valid & ~subject
        for v in variants:
            r = distort_render(ref[f, v][0], camera)
            row = {"frame": f, "variant": v, "reference_seconds": ref[f, v][1],
                   "cycles_preview": {"seconds": cyc[f, v][1], **_scores(distort_render(cyc[f, v][0], camera), r, where)}}
            for n in fast:
                row[n] = {"seconds": fast_secs[n, f, v], **_scores(distort_render(fast_imgs[n, f, v], camera), r, where)}
            row["pixels"] = int(where.sum())
            rows.append(row)
    out["rows"] = rows
    keys = ["cycles_preview"] + list(fast)
    out["mean"] = {v: {k: {m: float(np.mean([r[k][m] for r in rows if r["variant"] == v]))
                           for m in ("seconds", "psnr_linear", "psnr_srgb")} for k in keys} for v in variants}
    for v in variants:
        m = out["mean"][v]
        for n in fast:
            m[n]["speedup"] = m["cycles_preview"]["seconds"] / m[n]["seconds"]
    return out
