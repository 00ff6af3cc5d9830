"""Hull occupancy -> a clean triangle mesh: the chosen pieces (or the largest component),
marching cubes, Taubin smoothing, optional quadric decimation to a triangle budget, and PLY output.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from calib.errors import InputError
from calib.fileio import atomic_path
from recon.grid import Grid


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
        t = self.vertices[self.faces]
        return float(0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1).sum())

    def volume(self) -> float:
        """Enclosed volume in cubic metres (signed sum of tetrahedra; the mesh should be closed)."""
        t = self.vertices[self.faces]
        return float(np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])).sum() / 6.0)


def largest_component(occupancy) -> np.ndarray:
    """(nx, ny, nz) bool -> the same with only its largest 26-connected component."""
    from scipy import ndimage

    labels, n = ndimage.label(occupancy, structure=np.ones((3, 3, 3), bool))
    if n <= 1:
        return np.asarray(occupancy, bool)
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    return labels == int(np.argmax(sizes))


def marching_cubes(occupancy, grid: Grid, distance=None) -> Mesh:
    """(nx, ny, nz) bool on ``grid`` -> its iso-surface (world).

    Without ``distance`` the surface lies halfway between inside and outside voxel centres;
    with it (callable (N, 3) world -> (N,) signed metres, e.g. :class:`recon.surface.SilhouetteDistance`)
    it lies where that distance is zero, within the same voxels (:func:`recon.surface.surface_field`).
    """
    from skimage import measure

    if not np.any(occupancy):
        raise InputError("meshing: the hull is empty")
    if distance is None:
        vol, level = np.pad(np.asarray(occupancy, np.float32), 1), 0.5
    else:
        from recon.surface import surface_field

        vol = np.pad(surface_field(occupancy, grid, distance), 1, constant_values=-grid.voxel_size)
        level = 0.0
    v, f, _, _ = measure.marching_cubes(vol, level=level, spacing=(grid.voxel_size,) * 3)
    v = v + grid.origin + (0.5 - 1.0) * grid.voxel_size  # padded index 1 is voxel 0, whose centre is +0.5
    return Mesh(v, f[:, ::-1].astype(np.int64))  # skimage faces point inward for level sets of occupancy


def taubin(mesh: Mesh, iterations: int = 10, lamb: float = 0.5, nu: float = 0.53) -> Mesh:
    """Taubin smoothing (trimesh): removes the voxel staircase without shrinking the shape."""
    if iterations <= 0:
        return mesh
    import trimesh
    from trimesh import smoothing

    tm = trimesh.Trimesh(mesh.vertices.copy(), mesh.faces, process=False)
    smoothing.filter_taubin(tm, lamb=lamb, nu=nu, iterations=iterations)
    return Mesh(np.asarray(tm.vertices), mesh.faces)


def decimate(mesh: Mesh, budget: int) -> Mesh:
    """Quadric decimation (open3d) to at most ``budget`` triangles; unchanged when already within it."""
    if budget <= 0 or mesh.n_faces <= budget:
        return mesh
    import open3d as o3d

    m = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(mesh.vertices),
                                  o3d.utility.Vector3iVector(mesh.faces.astype(np.int32)))
    m = m.simplify_quadric_decimation(target_number_of_triangles=int(budget))
    m.remove_unreferenced_vertices()
    return Mesh(np.asarray(m.vertices), np.asarray(m.triangles, np.int64))


def crop(occupancy, grid: Grid) -> tuple[np.ndarray, Grid]:
    """(nx, ny, nz) bool -> the same cropped to its occupied box, and the matching sub-grid."""
    idx = np.argwhere(occupancy)
    if len(idx) == 0:
        raise InputError("meshing: the hull is empty")
    lo, hi = idx.min(0), idx.max(0) + 1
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
    """Write ``mesh`` as a binary PLY, atomically."""
    import trimesh

    tm = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    with atomic_path(path, force) as tmp:
        tmp.write_bytes(tm.export(file_type="ply"))
    return path


def read_ply(path) -> Mesh:
    """Read a triangle mesh (PLY or any format trimesh knows); one-line error when unreadable."""
    import trimesh

    try:
        tm = trimesh.load(str(path), force="mesh", process=False)
    except Exception as e:  # trimesh raises many types
        raise InputError(f"{path}: cannot read the mesh ({e})") from None
    if len(tm.faces) == 0:
        raise InputError(f"{path}: the mesh has no triangles")
    return Mesh(np.asarray(tm.vertices, float), np.asarray(tm.faces, np.int64))
