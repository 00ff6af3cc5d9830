"""Mask decoding rules: binary = 0 plus at most one value; otherwise threshold at 127."""

import numpy as np

from studio.sequence.masks import is_binary, mask_channel, to_mask


def test_binary_masks_keep_every_nonzero_pixel():
    for value in (1, 100, 255):
        raw = np.array([[0, value], [value, 0]], np.uint8)
        mask, thresholded = to_mask(raw)
        assert not thresholded and mask.tolist() == [[False, True], [True, False]]
    empty, thresholded = to_mask(np.zeros((2, 2), np.uint8))
    assert not thresholded and not empty.any()


def test_grey_masks_are_thresholded_at_127():
    raw = np.array([[0, 127, 128, 255]], np.uint8)
    mask, thresholded = to_mask(raw)
    assert thresholded and mask.tolist() == [[False, False, True, True]]
    assert not is_binary(np.array([[10, 255]], np.uint8))  # two nonzero values


def test_sixteen_bit_and_multichannel_masks():
    raw16 = np.array([[0, 127 * 257, 128 * 257, 65535]], np.uint16)
    assert to_mask(raw16)[0].tolist() == [[False, False, True, True]]
    bgr = np.zeros((1, 2, 3), np.uint8)
    bgr[0, 1, 2] = 255  # a red pixel counts as subject
    assert mask_channel(bgr).tolist() == [[0, 255]]
    bgra = np.full((1, 2, 4), 200, np.uint8)
    bgra[0, 0, 3] = 0
    assert to_mask(bgra)[0].tolist() == [[False, True]]


def test_forced_threshold_does_not_flag():
    mask, thresholded = to_mask(np.array([[0, 100, 200]], np.uint8), force_threshold=True)
    assert mask.tolist() == [[False, False, True]] and not thresholded
