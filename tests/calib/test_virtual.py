import numpy as np
import pytest

from calib.errors import InputError
from calib.virtual import CanonicalFrame


def test_canonical_frame_round_trips_with_its_plane():
    frame = CanonicalFrame([0.4, -0.2, 0.1], 1.7, n=64, pad=1.25, up=[0.1, 0.0, 1.0])
    L = np.array([2.0, 1.0, 2.6])
    d = frame.to_dict(L)
    assert d["size"] == pytest.approx(1.25 * 1.7) and np.allclose(d["center"], frame.center)
    assert np.allclose(d["normal"], (frame.center - L) / np.linalg.norm(frame.center - L))
    back = CanonicalFrame.from_dict(d)
    assert np.allclose(back.camera(L).K, frame.camera(L).K) and np.allclose(back.camera(L).R, frame.camera(L).R)
    assert back.n == 64 and np.allclose(back.up, frame.up)


def test_from_dict_refuses_inconsistent_or_missing_fields():
    d = CanonicalFrame([0, 0, 0], 1.7).to_dict([2.0, 0.0, 2.0])
    with pytest.raises(InputError, match="size"):
        CanonicalFrame.from_dict({**d, "size": 3.0}, "frames.json")
    with pytest.raises(InputError, match="normal"):
        CanonicalFrame.from_dict({**d, "normal": [0.0, 0.0, 1.0]})
    with pytest.raises(InputError, match="needs g, h"):
        CanonicalFrame.from_dict({"g": [0, 0, 0]})
