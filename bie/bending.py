"""Bending rigidity of the membrane: a discrete dihedral-angle (hinge) energy.

A membrane without bending rigidity is ill-posed under compression: at low Ca
the neo-Hookean capsule in shear has compressive tensions near its equator and
wrinkles on the scale of the mesh (Lac, Barthès-Biesel, Pelekasis & Tsamopoulos,
JFM 516, 2004), which a finer mesh resolves instead of removing.  Capsule codes
add a small bending modulus κ_B.  Here the Helfrich energy with the rest shape's
curvature as spontaneous curvature is discretised on the hinges (interior edges)
of the triangulation (Kantor & Nelson 1987; Gompper & Kroll 1996):

    E_b = k_b Σ_edges [1 − cos(θ_e − θ_e⁰)],   k_b = 2√3 κ_B,

with θ_e the signed angle between the outward normals of the two triangles of
edge e and θ_e⁰ its rest value, so the rest shape (the sphere) costs nothing.
For small angles E_b → (k_b/2) Σ (θ − θ⁰)².  The factor k_b/κ_B is fixed on
the sphere: on an equilateral triangulation of edge l the angle across an edge
is θ ≈ l/(√3 R), so Σ (1 − cos θ) → 4π/√3 and E_b of a sphere measured from the
flat state equals the Helfrich (κ_B/2) ∫ (c1 + c2)² dA = 8πκ_B for
k_b = 2√3 κ_B (the icospheres give 3.43 κ_B at nsub 3–5, 1 % off; the hinge
model is not isotropic in curvature, Gompper & Kroll 1996, so κ_B is the
modulus of near-spherical shapes).
The nodal forces are the exact gradient −∂E_b/∂x (∂θ/∂x as in Bridson, Marino &
Fedkiw 2003), like the neo-Hookean part.

Units: κ_B is given as the dimensionless E_b = κ_B/(G a²) (the usual reduced
bending modulus of capsule studies, e.g. Pozrikidis 2001, Le 2010), so the
ratio of bending to shear rigidity does not change with Ca.
"""
from __future__ import annotations

import numpy as np

from . import _kernels as K
from .mesh import Mesh

#: k_b / κ_B of the hinge energy (the sphere's Helfrich energy, see the module docstring)
HINGE_FACTOR = 2.0 * np.sqrt(3.0)


def hinges(faces: np.ndarray) -> np.ndarray:
    """Hinges (a, b, c, d) of a closed, consistently oriented triangulation.

    Edge a→b runs in triangle (a, b, c); d is the wing of the neighbour (b, a, d).
    Each interior edge appears once (a < b).
    """
    faces = np.asarray(faces, dtype=np.int64)
    a = faces.ravel()
    b = np.roll(faces, -1, axis=1).ravel()
    c = np.roll(faces, -2, axis=1).ravel()
    wing = {(int(i), int(j)): int(k) for i, j, k in zip(a, b, c)}
    out = []
    for (i, j), k in wing.items():
        if i < j:
            d = wing.get((j, i))
            if d is None:
                raise ValueError(f"edge {i}-{j} has one triangle: the surface is not closed "
                                 "or not consistently oriented")
            out.append((i, j, k, d))
    return np.array(out, dtype=np.int64).reshape(-1, 4)


def dihedral_angles(x: np.ndarray, hinge: np.ndarray) -> np.ndarray:
    """Signed angle θ between the outward normals of each hinge's two triangles (NumPy)."""
    a, b, c, d = (x[hinge[:, i]] for i in range(4))
    t = b - a
    t /= np.linalg.norm(t, axis=1)[:, None]
    n1 = np.cross(c - a, c - b)
    n2 = np.cross(d - b, d - a)
    n1 /= np.linalg.norm(n1, axis=1)[:, None]
    n2 /= np.linalg.norm(n2, axis=1)[:, None]
    return np.arctan2(np.einsum("ij,ij->i", np.cross(n1, n2), t), np.einsum("ij,ij->i", n1, n2))


class DihedralBending:
    """Hinge bending energy about the rest shape, κ_B = ``modulus`` (absolute units)."""

    def __init__(self, rest: Mesh, modulus: float):
        if not (np.isfinite(modulus) and modulus >= 0):
            raise ValueError(f"bending modulus must be ≥ 0, got {modulus}")
        self.kappa = float(modulus)
        self.kb = HINGE_FACTOR * self.kappa
        self.hinges = hinges(rest.faces)
        self.theta0 = np.ascontiguousarray(dihedral_angles(rest.x, self.hinges))

    def add_forces(self, x: np.ndarray, out: np.ndarray) -> float:
        """Add −∂E_b/∂x to ``out`` (N, 3) in place; return E_b (numba)."""
        if self.kb == 0.0:
            return 0.0
        return K.dihedral_bending_forces(np.ascontiguousarray(x, dtype=float), self.hinges,
                                         self.theta0, self.kb, out)

    def forces(self, x: np.ndarray):
        out = np.zeros_like(np.asarray(x, dtype=float))
        return out, self.add_forces(x, out)

    def energy(self, x: np.ndarray) -> float:
        return self.forces(x)[1]

    # ---------------------------------------------------- NumPy reference
    def forces_reference(self, x: np.ndarray):
        """Plain-NumPy reference of :meth:`forces` (same formulas, vectorised)."""
        x = np.asarray(x, dtype=float)
        h = self.hinges
        a, b, c, d = (x[h[:, i]] for i in range(4))
        e = b - a
        el = np.linalg.norm(e, axis=1)
        t = e / el[:, None]
        n1 = np.cross(c - a, c - b)
        n2 = np.cross(d - b, d - a)
        s1 = np.einsum("ij,ij->i", n1, n1)
        s2 = np.einsum("ij,ij->i", n2, n2)
        th = dihedral_angles(x, h) - self.theta0
        g = -self.kb * np.sin(th)
        w1 = (n1 / s1[:, None])
        w2 = (n2 / s2[:, None])
        dot = lambda p, q: np.einsum("ij,ij->i", p, q)[:, None]  # noqa: E731
        uc = -el[:, None] * w1
        ud = -el[:, None] * w2
        ua = -(dot(c - b, t) * w1 + dot(d - b, t) * w2)
        ub = dot(c - a, t) * w1 + dot(d - a, t) * w2
        out = np.zeros_like(x)
        for idx, u in zip(h.T, (ua, ub, uc, ud)):
            np.add.at(out, idx, g[:, None] * u)
        return out, float((self.kb * (1.0 - np.cos(th))).sum())
