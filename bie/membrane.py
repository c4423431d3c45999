"""Neo-Hookean membrane on linear triangles: energy and exact nodal forces.

Strain-energy per reference area (Barthès-Biesel & Rallison 1981; Ramanujan &
Pozrikidis 1998), principal stretches λ1, λ2, shear modulus G = 1/Ca in the
units of this package (μ = γ̇ = a = 1):

    W = (G/2) (λ1² + λ2² + 1/(λ1² λ2²) − 3) = (G/2) (tr C + 1/det C − 3),

with C = FᵀF the in-plane right Cauchy–Green tensor of the element.  Each
triangle is mapped affinely from its rest shape: F = D_s D_m⁻¹, where D_s
(3 × 2) holds the current edges x1 − x0, x2 − x0 and D_m (2 × 2) the rest edges
in an orthonormal frame of the rest triangle.  The discrete energy is
E = Σ_e A0_e W(F_e) and the nodal forces are its exact gradient, −∂E/∂x
(the finite-element form of Charrier, Shrivastava & Wu 1989):

    P = ∂W/∂F = G (F − F C⁻¹ / det C),   ∂E/∂[x1, x2] = A0 P D_m⁻ᵀ.

The linearised moduli are shear G and area dilatation K = 3G.  The Cauchy
tension of an element (per deformed length) is τ = P Fᵀ / J with J = √det C;
isotropic stretch λ gives τ = G (1 − λ⁻⁶) in the plane.

The membrane force on the fluid is f = −∂E/∂x per node; divided by the node
area it is the traction used by the single layer.

:class:`Membrane` is the membrane of a capsule: the neo-Hookean shear/area
energy plus, optionally, the hinge bending energy of :mod:`bie.bending`
(reduced modulus E_b = κ_B/(G a²)); its forces are the exact gradient of the sum.
"""
from __future__ import annotations

import numpy as np

from . import _kernels as K
from .bending import DihedralBending
from .mesh import Mesh, node_areas


def _rest_frames(x: np.ndarray, faces: np.ndarray):
    """D_m⁻¹ (M, 2, 2) and rest areas A0 (M,) of each triangle."""
    a, b, c = x[faces[:, 0]], x[faces[:, 1]], x[faces[:, 2]]
    e1, e2 = b - a, c - a
    t1 = e1 / np.linalg.norm(e1, axis=1)[:, None]
    n = np.cross(e1, e2)
    a0 = 0.5 * np.linalg.norm(n, axis=1)
    if np.any(a0 <= 0.0):
        raise ValueError("rest mesh has degenerate triangles")
    n /= (2.0 * a0)[:, None]
    t2 = np.cross(n, t1)
    dm = np.empty((len(faces), 2, 2))
    dm[:, 0, 0] = np.einsum("ij,ij->i", e1, t1)
    dm[:, 1, 0] = np.einsum("ij,ij->i", e1, t2)
    dm[:, 0, 1] = np.einsum("ij,ij->i", e2, t1)
    dm[:, 1, 1] = np.einsum("ij,ij->i", e2, t2)
    return np.ascontiguousarray(np.linalg.inv(dm)), a0


class NeoHookean:
    """Neo-Hookean membrane with a given rest mesh and shear modulus G."""

    def __init__(self, rest: Mesh, shear_modulus: float):
        if not np.isfinite(shear_modulus) or shear_modulus <= 0:
            raise ValueError(f"shear modulus must be > 0, got {shear_modulus}")
        self.rest = rest
        self.faces = np.ascontiguousarray(rest.faces, dtype=np.int64)
        self.G = float(shear_modulus)
        self.dminv, self.a0 = _rest_frames(rest.x, self.faces)

    @classmethod
    def from_capillary_number(cls, rest: Mesh, ca: float, radius: float = 1.0) -> "NeoHookean":
        """G = μγ̇r/Ca: Ca defined on the capsule's own rest radius r (the paper's definition
        of Ca at r = a = 1, G = 1/Ca)."""
        if not np.isfinite(ca) or ca <= 0:
            raise ValueError(f"Ca must be > 0, got {ca}")
        if not np.isfinite(radius) or radius <= 0:
            raise ValueError(f"radius must be > 0, got {radius}")
        return cls(rest, radius / ca)

    def forces(self, x: np.ndarray, out: np.ndarray | None = None):
        """Nodal forces −∂E/∂x on the fluid (N, 3) and the energy E (numba)."""
        x = np.ascontiguousarray(x, dtype=float)
        if out is None:
            out = np.empty_like(x)
        energy = K.neo_hookean_forces(x, self.faces, self.dminv, self.a0, self.G, out)
        return out, energy

    def energy(self, x: np.ndarray) -> float:
        return self.forces(x)[1]

    def traction(self, x: np.ndarray) -> np.ndarray:
        """Force per area at the nodes: nodal force / barycentric node area."""
        fn, _ = self.forces(x)
        return fn / node_areas(x, self.faces)[:, None]

    # ---------------------------------------------------- NumPy reference
    def deformation_gradient(self, x: np.ndarray) -> np.ndarray:
        """F = D_s D_m⁻¹ per element, shape (M, 3, 2)."""
        a, b, c = x[self.faces[:, 0]], x[self.faces[:, 1]], x[self.faces[:, 2]]
        ds = np.stack([b - a, c - a], axis=-1)
        return ds @ self.dminv

    def forces_reference(self, x: np.ndarray):
        """Plain-NumPy reference of :meth:`forces`."""
        F = self.deformation_gradient(x)
        C = np.swapaxes(F, 1, 2) @ F
        det = np.linalg.det(C)
        W = 0.5 * self.G * (np.trace(C, axis1=1, axis2=2) + 1.0 / det - 3.0)
        P = self.G * (F - F @ np.linalg.inv(C) / det[:, None, None])
        H = self.a0[:, None, None] * P @ np.swapaxes(self.dminv, 1, 2)
        out = np.zeros_like(x)
        np.add.at(out, self.faces[:, 1], -H[:, :, 0])
        np.add.at(out, self.faces[:, 2], -H[:, :, 1])
        np.add.at(out, self.faces[:, 0], H[:, :, 0] + H[:, :, 1])
        return out, float((self.a0 * W).sum())

    def cauchy_tension(self, x: np.ndarray) -> np.ndarray:
        """In-plane Cauchy tension τ = P Fᵀ / J per element, shape (M, 3, 3)."""
        F = self.deformation_gradient(x)
        C = np.swapaxes(F, 1, 2) @ F
        det = np.linalg.det(C)
        P = self.G * (F - F @ np.linalg.inv(C) / det[:, None, None])
        return P @ np.swapaxes(F, 1, 2) / np.sqrt(det)[:, None, None]


class Membrane:
    """A capsule membrane: neo-Hookean (G = r/Ca) plus hinge bending κ_B = E_b G r².

    Parameters
    ----------
    rest : rest mesh (the sphere of radius r; its curvature is the spontaneous curvature)
    ca : capillary number μγ̇r/G, on the capsule's own rest radius
    bending : reduced bending modulus E_b = κ_B/(G r²) ≥ 0 (0: no bending energy)
    radius : rest radius r in units of the reference radius a (default 1)
    """

    def __init__(self, rest: Mesh, ca: float, bending: float = 0.0, radius: float = 1.0):
        if not (np.isfinite(bending) and bending >= 0):
            raise ValueError(f"bending modulus E_b must be ≥ 0, got {bending}")
        self.shear = NeoHookean.from_capillary_number(rest, ca, radius)
        self.faces = self.shear.faces
        self.G = self.shear.G
        self.bending = float(bending)
        kappa = self.bending * self.G * radius * radius
        self.bend = DihedralBending(rest, kappa) if self.bending > 0 else None

    def forces(self, x: np.ndarray, out: np.ndarray | None = None):
        """Nodal forces −∂E/∂x on the fluid (N, 3) and the energy E."""
        out, energy = self.shear.forces(x, out)
        if self.bend is not None:
            energy += self.bend.add_forces(x, out)
        return out, energy

    def energy(self, x: np.ndarray) -> float:
        return self.forces(x)[1]

    def forces_reference(self, x: np.ndarray):
        """Plain-NumPy reference of :meth:`forces`."""
        f, e = self.shear.forces_reference(x)
        if self.bend is not None:
            fb, eb = self.bend.forces_reference(x)
            f, e = f + fb, e + eb
        return f, e
