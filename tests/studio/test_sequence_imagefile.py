"""Frame sizes from PNG and JPEG headers agree with OpenCV's decoder."""

import cv2
import numpy as np
import pytest

from calib.errors import InputError
from studio.sequence.imagefile import header_size


@pytest.mark.parametrize("suffix, params", [(".png", []), (".jpg", []),
                                            (".jpg", [cv2.IMWRITE_JPEG_PROGRESSIVE, 1])])
def test_header_size_matches_decoder(tmp_path, suffix, params):
    path = tmp_path / f"000000{suffix}"
    img = np.random.default_rng(0).integers(0, 255, (23, 37, 3), dtype=np.uint8)
    assert cv2.imwrite(str(path), img, params)
    h, w = cv2.imread(str(path)).shape[:2]
    assert header_size(path) == (w, h) == (37, 23)


@pytest.mark.parametrize("suffix, kind", [(".png", "PNG"), (".jpg", "JPEG")])
def test_corrupt_header(tmp_path, suffix, kind):
    path = tmp_path / f"000000{suffix}"
    path.write_bytes(b"\xff\xd8\xff" if suffix == ".jpg" else b"\x89PNG")
    with pytest.raises(InputError) as e:
        header_size(path)
    assert str(e.value) == f"{path}: corrupt or not a {kind} file (unreadable header)"
