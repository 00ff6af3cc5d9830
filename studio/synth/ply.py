"""A tiny binary PLY writer for triangle meshes (the truth meshes of synthetic sequences)."""

from __future__ import annotations

import numpy as np

from calib.fileio import atomic_path


def ply_bytes(vertices, faces) -> bytes:
    """(V, 3) float vertices and (F, 3) int faces -> a binary little-endian PLY file's bytes.

    Vertices are stored as float32 (sub-micrometre at studio scale), faces as
    ``uchar`` counts with ``int`` indices, which every PLY reader accepts.
    """
    v = np.ascontiguousarray(np.asarray(vertices, "<f4").reshape(-1, 3))
    f = np.asarray(faces, np.int64).reshape(-1, 3)
    rows = np.empty(len(f), dtype=[("n", "u1"), ("idx", "<i4", (3,))])
    rows["n"], rows["idx"] = 3, f
    header = ("ply\nformat binary_little_endian 1.0\n"
              f"element vertex {len(v)}\nproperty float x\nproperty float y\nproperty float z\n"
              f"element face {len(f)}\nproperty list uchar int vertex_indices\nend_header\n")
    return header.encode("ascii") + v.tobytes() + rows.tobytes()


def write_ply_atomic(path, vertices, faces, force: bool = True):
    """Write (V, 3) float vertices, world and (F, 3) int faces to ``path`` as binary PLY, atomically."""
    with atomic_path(path, force) as tmp:
        tmp.write_bytes(ply_bytes(vertices, faces))
    return path
