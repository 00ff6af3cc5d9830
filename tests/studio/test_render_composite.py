"""Compositing the subject over a render; quality presets."""

import numpy as np
import pytest

from calib.camera import Camera
from calib.errors import InputError
from studio.render.composite import FLAT_SILHOUETTE, composite, soft_alpha, srgb_to_linear
from studio.render.presets import quality


def test_alpha_over_with_soft_edges():
    render = np.full((20, 20, 4), 0.5, np.float32)
    mask = np.zeros((20, 20), np.uint8)
    mask[5:15, 5:15] = 255
    rgb = np.zeros((20, 20, 3), np.uint8)
    rgb[..., 0] = 255
    out = composite(render, mask, rgb)
    np.testing.assert_allclose(out[10, 10], [1, 0, 0], atol=1e-3)  # inside: the subject
    np.testing.assert_allclose(out[0, 0], [0.5, 0.5, 0.5])  # outside: the render
    edge = out[10, 5, 0]
    assert 0.5 < edge < 1.0  # a soft edge, between the two
    flat = composite(render, mask)
    np.testing.assert_allclose(flat[10, 10], FLAT_SILHOUETTE, atol=1e-3)
    with pytest.raises(InputError):
        composite(render, mask[:10])


def test_matte_is_used_as_is_and_srgb_decodes():
    matte = np.linspace(0, 1, 16, dtype=np.float32).reshape(4, 4)
    np.testing.assert_allclose(soft_alpha(matte), matte)
    assert srgb_to_linear(np.array([[[255, 0, 188]]], np.uint8))[0, 0] == pytest.approx([1, 0, 0.5], abs=0.01)


def test_presets_and_overrides():
    cam = Camera.look_at([3, 0, 1], [0, 0, 1], image_size=(640, 480))
    q = quality("preview")
    assert (q.width, q.samples, q.denoise) == (320, 16, True)
    assert q.render_camera(cam).image_size == (320, 240)
    assert quality("final").render_camera(cam) is cam
    q = quality("preview", width=160, samples=4, denoise=False)
    assert (q.render_camera(cam).image_size, q.samples, q.denoise) == ((160, 120), 4, False)
    with pytest.raises(InputError):
        quality("ultra")
