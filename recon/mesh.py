"""Hull occupancy -> a clean triangle mesh: the chosen pieces (or the largest component),
marching cubes, Taubin smoothing, optional quadric decimation to a triangle budget; and the
project's one PLY reader and writer (:func:`read_ply`, :func:`write_ply`).
"""

from __future__ import annotations

from dataclasses import dataclass

import fast_simplification
import numpy as np
from scipy import ndimage
from scipy.sparse import csr_matrix
from skimage import measure

from calib.errors import InputError
from calib.fileio import atomic_path
from recon.grid import Grid, occupied_box
from recon.surface import surface_field


@dataclass(frozen=True, eq=False)
class Mesh:
    """Attributes:
        vertices: (V, 3) float, world.
        faces: (F, 3) int, counter-clockwise seen from outside.
    """

    vertices: np.ndarray
    faces: np.ndarray

    @property
    def n_faces(self) -> int:
        return len(self.faces)

    def area(self) -> float:
        """Surface area in square metres."""
        v = np.asarray(self.vertices, float)
        f = np.asarray(self.faces).reshape(-1, 3)
        x, y, z = (np.ascontiguousarray(v[:, k]) for k in range(3))  # per coordinate: no (F, 3, 3) gather
        p = [(c.take(f[:, 0]), c.take(f[:, 1]), c.take(f[:, 2])) for c in (x, y, z)]
        a = [c1 - c0 for c0, c1, _ in p]
        b = [c2 - c0 for c0, _, c2 in p]
        cx = a[1] * b[2] - a[2] * b[1]
        cy = a[2] * b[0] - a[0] * b[2]
        cz = a[0] * b[1] - a[1] * b[0]
        return float(0.5 * np.sqrt(cx * cx + cy * cy + cz * cz).sum())

    def volume(self) -> float:
        """Enclosed volume in cubic metres (signed sum of tetrahedra; the mesh should be closed)."""
        t = self.vertices[self.faces]
        return float(np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])).sum() / 6.0)


def largest_component(occupancy) -> np.ndarray:
    """(nx, ny, nz) bool -> the same with only its largest 26-connected component."""

    labels, n = ndimage.label(occupancy, structure=np.ones((3, 3, 3), bool))
    if n <= 1:
        return np.asarray(occupancy, bool)
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    return labels == int(np.argmax(sizes))


def _mixed_cubes(inside) -> np.ndarray:
    """(nx, ny, nz) bool -> the same shape, True at every corner of each cube whose 8 corners are not
    all on one side: the only cubes marching cubes puts triangles in. skimage tests one corner of each
    cube against its ``mask``; marking all 8 makes the output the same as without a mask, only faster."""
    a = inside.view(np.uint8)
    nx, ny, nz = (max(d - 1, 0) for d in a.shape)
    n = np.zeros((nx, ny, nz), np.uint8)
    for i in (0, 1):
        for j in (0, 1):
            for k in (0, 1):
                n += a[i:nx + i, j:ny + j, k:nz + k]
    mixed = (n > 0) & (n < 8)
    mask = np.zeros(a.shape, bool)
    for i in (0, 1):
        for j in (0, 1):
            for k in (0, 1):
                mask[i:nx + i, j:ny + j, k:nz + k] |= mixed
    return mask


def marching_cubes(occupancy, grid: Grid, distance=None) -> Mesh:
    """(nx, ny, nz) bool on ``grid`` -> its iso-surface (world).

    Without ``distance`` the surface lies halfway between inside and outside voxel centres;
    with it (callable (N, 3) world -> (N,) signed metres, e.g. :class:`recon.surface.SilhouetteDistance`)
    it lies where that distance is zero, within the same voxels (:func:`recon.surface.surface_field`).
    """

    if not np.any(occupancy):
        raise InputError("meshing: the hull is empty")
    if distance is None:
        vol, level = np.pad(np.asarray(occupancy, np.float32), 1), 0.5
    else:
        vol = np.pad(surface_field(occupancy, grid, distance), 1, constant_values=-grid.voxel_size)
        level = 0.0
    v, f, _, _ = measure.marching_cubes(vol, level=level, spacing=(grid.voxel_size,) * 3,
                                        mask=_mixed_cubes(vol > level))
    v = v + grid.origin + (0.5 - 1.0) * grid.voxel_size  # padded index 1 is voxel 0, whose centre is +0.5
    return Mesh(v, f[:, ::-1].astype(np.int64))  # skimage faces point inward for level sets of occupancy


def umbrella_operator(faces, n_vertices: int):
    """(F, 3) faces -> (V, V) scipy.sparse CSR: the equal-weight Laplacian ("umbrella") of the mesh.

    Row ``a`` holds ``1 / k`` at each of the ``k`` vertices that ``a``'s faces' directed edges ``a -> b``
    lead to, each once, as trimesh's ``laplacian_calculation(equal_weight=True)``; a vertex without
    neighbours has an empty row.
    """

    f = np.asarray(faces, np.int64).reshape(-1, 3)
    src, dst = f.ravel(), f[:, [1, 2, 0]].ravel()
    lap = csr_matrix((np.ones(len(src)), (src, dst)), shape=(n_vertices, n_vertices))  # duplicates summed
    lap.sort_indices()
    count = np.diff(lap.indptr)
    lap.data = np.repeat(1.0 / np.maximum(count, 1), count)  # each neighbour once, weighted 1 / k
    return lap


def taubin(mesh: Mesh, iterations: int = 10, lamb: float = 0.5, nu: float = 0.53) -> Mesh:
    """Taubin smoothing: removes the voxel staircase without shrinking the shape.

    Each pass moves every vertex towards the mean of its neighbours (:func:`umbrella_operator`), by
    ``lamb`` on even passes and by ``-nu`` on odd ones (trimesh's ``filter_taubin``, without trimesh).
    """
    if iterations <= 0 or mesh.n_faces == 0:
        return mesh
    v = np.array(mesh.vertices, float)
    lap = umbrella_operator(mesh.faces, len(v))
    for index in range(iterations):
        dot = lap @ v - v
        if index % 2 == 0:
            v += lamb * dot
        else:
            v -= nu * dot
    return Mesh(v, mesh.faces)


def decimate(mesh: Mesh, budget: int, slack: float = 1.0) -> Mesh:
    """Quadric edge-collapse decimation (Fast Quadric Mesh Simplification, via ``fast_simplification``)
    to at most ``budget`` triangles; unchanged when within ``slack`` times the budget."""
    if budget <= 0 or mesh.n_faces <= slack * budget:
        return mesh

    v, f = fast_simplification.simplify(np.ascontiguousarray(mesh.vertices, np.float64),
                                        np.ascontiguousarray(mesh.faces, np.int32),
                                        target_count=int(budget), agg=7)
    f = np.asarray(f, np.int64).reshape(-1, 3)
    used = np.zeros(len(v), bool)
    used[f.ravel()] = True
    if not used.all():  # drop unreferenced vertices
        remap = np.cumsum(used) - 1
        v, f = v[used], remap[f]
    return Mesh(np.asarray(v, float), f)


def crop(occupancy, grid: Grid) -> tuple[np.ndarray, Grid]:
    """(nx, ny, nz) bool -> the same cropped to its occupied box, and the matching sub-grid."""
    box = occupied_box(occupancy)
    if box is None:
        raise InputError("meshing: the hull is empty")
    lo, hi = np.array([s.start for s in box]), np.array([s.stop for s in box])
    sub = Grid(grid.origin + lo * grid.voxel_size, grid.voxel_size, tuple(hi - lo))
    return occupancy[lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]], sub


def hull_mesh(occupancy, grid: Grid, smooth: int = 10, budget: int = 0, largest_only: bool = True,
              distance=None) -> Mesh:
    """Occupancy -> largest component (unless ``largest_only`` is False: the pieces are already chosen,
    see :mod:`recon.components`) -> marching cubes (on ``distance`` when given, see
    :func:`marching_cubes`) -> Taubin (``smooth`` iterations) -> decimation."""
    occ, sub = crop(occupancy, grid)
    if largest_only:
        occ = largest_component(occ)
    return decimate(taubin(marching_cubes(occ, sub, distance), smooth), budget)


def write_ply(path, mesh: Mesh, force: bool = True):
    """Write ``mesh`` as a binary PLY (:func:`ply_bytes`), atomically; the project's one PLY writer."""
    with atomic_path(path, force) as tmp:
        tmp.write_bytes(ply_bytes(mesh.vertices, mesh.faces))
    return path


def read_ply(path) -> Mesh:
    """Read a triangle mesh (PLY or any format trimesh knows); one-line error when unreadable.

    The project's one mesh reader (hulls, truth meshes). Files in the layout that
    :func:`ply_bytes` writes are read directly with numpy; anything else goes through trimesh.
    """
    mesh = _read_own_ply(path)
    if mesh is not None:
        return mesh
    import trimesh

    try:
        tm = trimesh.load(str(path), force="mesh", process=False)
    except Exception as e:  # trimesh raises many types
        raise InputError(f"{path}: cannot read the mesh ({e})") from None
    if len(tm.faces) == 0:
        raise InputError(f"{path}: the mesh has no triangles")
    return Mesh(np.asarray(tm.vertices, float), np.asarray(tm.faces, np.int64))


def _read_own_ply(path) -> Mesh | None:
    """The mesh of a PLY in :func:`ply_bytes`'s exact layout, or None for any other file."""
    try:
        data = open(path, "rb").read()
    except OSError as e:
        raise InputError(f"{path}: cannot read the mesh ({e.strerror})") from None
    end = data.find(b"end_header\n")
    if not data.startswith(b"ply\n") or end < 0:
        return None
    header = data[:end].decode("ascii", "replace").rstrip("\n").split("\n")
    lines = [ln for ln in header if not ln.startswith("comment")]
    try:
        nv, nf = int(lines[2].split()[2]), int(lines[6].split()[2])
    except (IndexError, ValueError):
        return None
    if lines != _ply_header(nv, nf).split("\n")[:-2]:
        return None  # another layout (ASCII, doubles, normals, ...): let trimesh read it
    body = np.frombuffer(data, np.uint8, offset=end + 11)
    if body.size != 12 * nv + 13 * nf:
        raise InputError(f"{path}: the mesh file is truncated or has extra bytes")
    v = np.frombuffer(body[:12 * nv].tobytes(), "<f4").reshape(nv, 3).astype(float)
    rows = np.frombuffer(body[12 * nv:].tobytes(), dtype=[("n", "u1"), ("idx", "<i4", (3,))])
    if nf == 0:
        raise InputError(f"{path}: the mesh has no triangles")
    if np.any(rows["n"] != 3) or rows["idx"].min() < 0 or rows["idx"].max() >= nv:
        raise InputError(f"{path}: the mesh has a face that is not a triangle of its vertices")
    return Mesh(v, rows["idx"].astype(np.int64))


def ply_bytes(vertices, faces) -> bytes:
    """(V, 3) float vertices, world and (F, 3) int faces -> a binary little-endian PLY file's bytes.

    Vertices are stored as float32 (sub-micrometre at studio scale), faces as
    ``uchar`` counts with ``int`` indices, which every PLY reader accepts (the layout
    trimesh writes, without its comment line).
    """
    v = np.ascontiguousarray(np.asarray(vertices, "<f4").reshape(-1, 3))
    f = np.asarray(faces, np.int64).reshape(-1, 3)
    rows = np.empty(len(f), dtype=[("n", "u1"), ("idx", "<i4", (3,))])
    rows["n"], rows["idx"] = 3, f
    return _ply_header(len(v), len(f)).encode("ascii") + v.tobytes() + rows.tobytes()


def _ply_header(n_vertices: int, n_faces: int) -> str:
    return ("ply\nformat binary_little_endian 1.0\n"
            f"element vertex {n_vertices}\nproperty float x\nproperty float y\nproperty float z\n"
            f"element face {n_faces}\nproperty list uchar int vertex_indices\nend_header\n")
