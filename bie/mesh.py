"""Triangulated closed surfaces: icosphere generation, geometry, and I/O.

A capsule surface is a closed, outward-oriented mesh of flat (linear) triangles
with vertices ``x`` (N, 3) and connectivity ``faces`` (M, 3).  For a triangle
with vertices a, b, c the outward area vector is ``½ (b − a) × (c − a)``.

Geometric moments use the divergence theorem over the tetrahedra that each
face spans with an origin o (Tonon 2004): a tetrahedron with vertices
0, p1, p2, p3 has volume ``V = p1 · (p2 × p3) / 6`` and second moment
``∫ x xᵀ dV = V/20 (Σ_k p_k p_kᵀ + (Σ_k p_k)(Σ_k p_k)ᵀ)``.  The Taylor
deformation parameter is taken from the equivalent ellipsoid of the volume
second moment, ``M = V/5 diag(l1², l2², l3²)`` (semi-axes l_k), not from node
positions, so it is insensitive to the nodal distribution.

Meshes come from ``pyvista.Icosphere`` (subdivided icosahedron) and are
written with ``meshio`` (VTU per snapshot; a ParaView ``.pvd`` index for a time series).
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

NSUB_RANGE = (1, 5)


@dataclasses.dataclass(frozen=True)
class Mesh:
    """A closed triangulated surface.

    Attributes
    ----------
    x : (N, 3) float array
        Vertex positions.
    faces : (M, 3) int array
        Vertex indices of each triangle, counter-clockwise seen from outside.
    """

    x: np.ndarray
    faces: np.ndarray

    @property
    def n_nodes(self) -> int:
        return self.x.shape[0]

    @property
    def n_faces(self) -> int:
        return self.faces.shape[0]

    def with_positions(self, x: np.ndarray) -> "Mesh":
        """The same connectivity with new vertex positions."""
        return Mesh(np.ascontiguousarray(x, dtype=float), self.faces)


def icosphere(nsub: int, radius: float = 1.0, center=(0.0, 0.0, 0.0)) -> Mesh:
    """Icosphere of ``nsub`` subdivisions, vertices projected onto the sphere.

    nsub = 1..5 gives 42, 162, 642, 2562, 10242 nodes.
    """
    lo, hi = NSUB_RANGE
    if not (isinstance(nsub, (int, np.integer)) and lo <= nsub <= hi):
        raise ValueError(f"nsub must be an integer in {lo}..{hi}, got {nsub!r}")
    import pyvista as pv

    sphere = pv.Icosphere(nsub=int(nsub), radius=1.0)
    x = np.asarray(sphere.points, dtype=float)
    x /= np.linalg.norm(x, axis=1)[:, None]
    faces = np.asarray(sphere.faces, dtype=np.int64).reshape(-1, 4)
    if not np.all(faces[:, 0] == 3):
        raise RuntimeError("pyvista icosphere is not purely triangular")
    faces = np.ascontiguousarray(faces[:, 1:])
    # Orient every triangle outward (normal · centroid > 0 on a sphere).
    a, b, c = x[faces[:, 0]], x[faces[:, 1]], x[faces[:, 2]]
    inward = np.einsum("ij,ij->i", np.cross(b - a, c - a), a + b + c) < 0
    faces[inward] = faces[inward][:, ::-1]
    return Mesh(radius * x + np.asarray(center, dtype=float), faces)


def icosphere_nodes(nsub: int) -> int:
    """Vertices of the icosphere of level ``nsub``: 10·4^nsub + 2."""
    return 10 * 4 ** int(nsub) + 2


def icosphere_level(n_nodes: int) -> int:
    """The nsub of an icosphere with ``n_nodes`` vertices (:func:`icosphere_nodes` inverted)."""
    return int(round(np.log((n_nodes - 2) / 10) / np.log(4)))


def area_vectors(x: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Outward area vectors ½ (b − a) × (c − a), shape (M, 3)."""
    a, b, c = x[faces[:, 0]], x[faces[:, 1]], x[faces[:, 2]]
    return 0.5 * np.cross(b - a, c - a)


def element_areas(x: np.ndarray, faces: np.ndarray) -> np.ndarray:
    return np.linalg.norm(area_vectors(x, faces), axis=1)


def element_normals(x: np.ndarray, faces: np.ndarray) -> np.ndarray:
    av = area_vectors(x, faces)
    return av / np.linalg.norm(av, axis=1)[:, None]


def node_areas(x: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Barycentric node areas: one third of the area of each adjacent triangle."""
    ar = element_areas(x, faces)
    out = np.zeros(x.shape[0])
    for k in range(3):
        np.add.at(out, faces[:, k], ar / 3.0)
    return out


def node_normals(x: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted unit vertex normals."""
    av = area_vectors(x, faces)
    out = np.zeros_like(x)
    for k in range(3):
        np.add.at(out, faces[:, k], av)
    return out / np.linalg.norm(out, axis=1)[:, None]


def volume_gradient(x: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """∂V/∂x_n of the enclosed volume, shape (N, 3).

    For the face (a, b, c), V_face = a · (b × c)/6, so ∂V/∂a = (b × c)/6 etc.
    A velocity u changes the discrete volume at rate Σ_n u_n · ∂V/∂x_n exactly.
    """
    a, b, c = x[faces[:, 0]], x[faces[:, 1]], x[faces[:, 2]]
    g = np.zeros_like(x)
    np.add.at(g, faces[:, 0], np.cross(b, c) / 6.0)
    np.add.at(g, faces[:, 1], np.cross(c, a) / 6.0)
    np.add.at(g, faces[:, 2], np.cross(a, b) / 6.0)
    return g


def volume(x: np.ndarray, faces: np.ndarray) -> float:
    a, b, c = x[faces[:, 0]], x[faces[:, 1]], x[faces[:, 2]]
    return float(np.einsum("ij,ij->", a, np.cross(b, c)) / 6.0)


def area(x: np.ndarray, faces: np.ndarray) -> float:
    return float(element_areas(x, faces).sum())


def centroid(x: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Volume centroid (first moment / volume)."""
    a, b, c = x[faces[:, 0]], x[faces[:, 1]], x[faces[:, 2]]
    vt = np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0
    return (vt[:, None] * (a + b + c) / 4.0).sum(axis=0) / vt.sum()


@dataclasses.dataclass(frozen=True)
class SurfaceMeasures:
    """What the time stepping needs of a surface at every evaluation, from one pass
    (:func:`measures`): volume, area, volume centroid, ∂V/∂x, nodal areas, unit node
    normals, the smallest element quality and the fold indicator (min over elements of
    the area vector dotted with the sum of its vertices' normals; ≤ 0: folded)."""

    volume: float
    area: float
    centroid: np.ndarray
    volume_gradient: np.ndarray
    node_areas: np.ndarray
    node_normals: np.ndarray
    min_quality: float
    min_fold: float


def measures(x: np.ndarray, faces: np.ndarray) -> SurfaceMeasures:
    """:class:`SurfaceMeasures` of the surface (x, faces), by the numba kernel
    ``_kernels.surface_measures``; :func:`volume`, :func:`area`, :func:`centroid`,
    :func:`volume_gradient`, :func:`node_areas`, :func:`node_normals` and
    :func:`element_quality` are its NumPy references.  (Those cost ~0.7 ms a capsule
    in NumPy call overhead, ~15 ms of every suspension evaluation of 24 capsules.)"""
    from . import _kernels as K

    x = np.ascontiguousarray(x, dtype=float)
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    g, na, nn, m = np.empty_like(x), np.empty(x.shape[0]), np.empty_like(x), np.empty(3)
    v, a, q, fold = K.surface_measures(x, faces, g, na, nn, m)
    return SurfaceMeasures(float(v), float(a), m / v, g, na, nn, float(q), float(fold))


def sharpest_fold_deg(x: np.ndarray, faces: np.ndarray) -> float:
    """The largest angle (degrees) between an element's area vector and the sum of its
    vertices' unit normals: near 0 on a smooth surface, 90 where :func:`measures`'
    ``min_fold`` reaches 0 (the solver's fold check), up to 180 for an element folded over."""
    m = measures(x, faces)
    a = area_vectors(x, faces)
    n = m.node_normals[faces].sum(axis=1)
    c = (a * n).sum(axis=1) / (np.linalg.norm(a, axis=1) * np.linalg.norm(n, axis=1))
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))).max())


def second_moment(x: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Central volume second moment ∫_V (x − c)(x − c)ᵀ dV, shape (3, 3)."""
    xc = x - centroid(x, faces)
    p1, p2, p3 = xc[faces[:, 0]], xc[faces[:, 1]], xc[faces[:, 2]]
    vt = np.einsum("ij,ij->i", p1, np.cross(p2, p3)) / 6.0
    s = p1 + p2 + p3
    m = (np.einsum("i,ij,ik->jk", vt, p1, p1) + np.einsum("i,ij,ik->jk", vt, p2, p2)
         + np.einsum("i,ij,ik->jk", vt, p3, p3) + np.einsum("i,ij,ik->jk", vt, s, s))
    return m / 20.0


def ellipsoid_axes(x: np.ndarray, faces: np.ndarray):
    """Semi-axes and axes of the ellipsoid with the same volume second moment.

    Returns
    -------
    lengths : (3,) array, descending
    axes : (3, 3) array, columns are the unit axes
    """
    m = second_moment(x, faces)
    v = volume(x, faces)
    w, vec = np.linalg.eigh(m)
    order = np.argsort(w)[::-1]
    return np.sqrt(5.0 * np.clip(w[order], 0.0, None) / v), vec[:, order]


def taylor_deformation(x: np.ndarray, faces: np.ndarray):
    """Taylor D = (L − B)/(L + B) and inclination θ (degrees) in the x–y plane.

    L, B are the semi-axes of the equivalent ellipsoid in the flow–gradient
    plane (the x–y block of the second moment, which holds a principal plane
    in simple shear by symmetry); θ is the angle of the major axis from the
    flow direction x, in (−90°, 90°].
    """
    m = second_moment(x, faces)[:2, :2]
    v = volume(x, faces)
    w, vec = np.linalg.eigh(m)
    lmaj, lmin = np.sqrt(5.0 * np.clip(w[::-1], 0.0, None) / v)
    ax = vec[:, 1]
    theta = np.degrees(np.arctan2(ax[1], ax[0]))
    if theta <= -90.0:
        theta += 180.0
    elif theta > 90.0:
        theta -= 180.0
    return float((lmaj - lmin) / (lmaj + lmin)), float(theta)


def edge_lengths(x: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Lengths of the three edges of every triangle, shape (M, 3)."""
    a, b, c = x[faces[:, 0]], x[faces[:, 1]], x[faces[:, 2]]
    return np.stack([np.linalg.norm(b - a, axis=1), np.linalg.norm(c - b, axis=1),
                     np.linalg.norm(a - c, axis=1)], axis=1)


def min_edge(x: np.ndarray, faces: np.ndarray) -> float:
    return float(edge_lengths(x, faces).min())


def element_quality(x: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Shape quality q = 4√3 A / Σ l² of each triangle (1 equilateral, → 0 degenerate)."""
    ar = element_areas(x, faces)
    l2 = (edge_lengths(x, faces) ** 2).sum(axis=1)
    return 4.0 * np.sqrt(3.0) * ar / l2


# ---------------------------------------------------------------- I/O
def _meshio_mesh(mesh: Mesh, point_data=None):
    import meshio

    return meshio.Mesh(mesh.x, [("triangle", mesh.faces)], point_data=point_data or {})


def write_vtu(path, mesh: Mesh, point_data=None) -> None:
    """Write one snapshot as VTU (ParaView-ready), atomically."""
    import meshio

    from margio.files import atomic_path

    with atomic_path(path) as tmp:
        meshio.write(tmp, _meshio_mesh(mesh, point_data), file_format="vtu")


def read_mesh(path) -> Mesh:
    """Read a triangle mesh written by :func:`write_vtu` (or any meshio format)."""
    import meshio

    m = meshio.read(path)
    tri = [c.data for c in m.cells if c.type == "triangle"]
    if not tri:
        raise ValueError(f"{path}: no triangle cells")
    return Mesh(np.ascontiguousarray(m.points, dtype=float),
                np.ascontiguousarray(np.concatenate(tri), dtype=np.int64))


class SeriesWriter:
    """A time series of snapshots: one VTU per time plus a ParaView ``.pvd`` index.

    The ``.pvd`` collection opens in ParaView as one animated data set; no
    HDF5 dependency is needed (unlike XDMF).
    """

    def __init__(self, path, mesh: Mesh):
        self.path = Path(path)
        if self.path.suffix != ".pvd":
            raise ValueError(f"series path must end in .pvd, got {self.path}")
        self.folder = self.path.with_suffix("")
        self.folder.mkdir(parents=True, exist_ok=True)
        self.faces = mesh.faces
        self.entries: list[tuple[float, str]] = []

    def write(self, t: float, x: np.ndarray, point_data=None) -> None:
        name = f"{self.folder.name}/{len(self.entries):05d}.vtu"
        write_vtu(self.path.parent / name, Mesh(np.asarray(x, float), self.faces), point_data)
        self.entries.append((float(t), name))
        self._write_index()

    def _write_index(self) -> None:
        rows = "\n".join(f'    <DataSet timestep="{t:.10g}" part="0" file="{f}"/>'
                         for t, f in self.entries)
        text = ('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n'
                f"  <Collection>\n{rows}\n  </Collection>\n</VTKFile>\n")
        from margio.files import write_text

        write_text(self.path, text)

    def close(self) -> None:
        self._write_index()
