"""Multi-camera sequences on disk: the folder format (docs/sequence_format.md) and its loader.

``open_sequence(seq_dir, calib_path=None, cameras=None) -> Sequence``. Imports numpy
only; OpenCV and trimesh are imported when frames or meshes are decoded.
"""

from studio.sequence.loader import Sequence, open_sequence
from studio.sequence.truth import Truth

__all__ = ["Sequence", "Truth", "open_sequence"]
