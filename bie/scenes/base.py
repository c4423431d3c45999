"""A scene: capsules in a background flow, with one Green's function.

The velocity of the membrane of capsule i (viscosity ratio λ = 1, so no
double layer; Pozrikidis 1992, eq. 5.3.9):

    u(x0) = u∞(x0) + (1/8π) Σ_j ∫_{S_j} G(x0, x)·f_j(x) dS(x),

where f_j is the traction (membrane force per deformed area) that capsule j
exerts on the fluid and G is the scene's Green's function (free space or
Blake wall).  A scene only says what is there; :class:`bie.solver.Solver`
advances it.
"""
from __future__ import annotations

import numpy as np

from ..capsule import Capsule
from ..greens import Green, free_space
from ..quadrature import QuadratureOptions, SingleLayer


class Scene:
    """Capsules in the flow ``flow`` with the Green's function ``green``."""

    def __init__(self, capsules: list[Capsule], flow, green: Green | None = None,
                 quadrature: QuadratureOptions | None = None):
        if not capsules:
            raise ValueError("a scene needs at least one capsule")
        self.capsules = list(capsules)
        self.flow = flow
        self.green = green or free_space()
        self.single_layer = SingleLayer(self.green, quadrature)

    def tractions(self, xs):
        return [c.membrane.traction(x) for c, x in zip(self.capsules, xs)]

    def velocities(self, xs: list[np.ndarray]) -> list[np.ndarray]:
        """Membrane velocity of every capsule at the positions ``xs``."""
        fs = self.tractions(xs)
        out = []
        for i, xi in enumerate(xs):
            u = self.flow.velocity(xi)
            for j, (cj, xj) in enumerate(zip(self.capsules, xs)):
                if i == j:
                    u += self.single_layer.velocity(xj, cj.faces, fs[j])
                else:
                    u += self.single_layer.velocity(xj, cj.faces, fs[j], targets=xi)
            out.append(u)
        return out
