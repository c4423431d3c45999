"""A scene: capsules in a background flow, with one Green's function.

The velocity of the membrane of capsule i (viscosity ratio λ = 1, so no
double layer; Pozrikidis 1992, eq. 5.3.9):

    u(x0) = u∞(x0) + (1/8π) Σ_j ∫_{S_j} G(x0, x)·f_j(x) dS(x),

where f_j is the traction (membrane force per deformed area) that capsule j
exerts on the fluid and G is the scene's Green's function (free space or
Blake wall).  A capsule's own surface always gets the full singular
quadrature.  A partner farther than ``far_gap`` (gap between bounding
spheres) acts through its nodal point forces, Σ_n G(x0, x_n)·F_n/8π, which
differs from the quadrature by O(h²/d²) — the cheap far-field evaluation;
nearer, the full nearly-singular quadrature is used.

:class:`SymmetricPair` is the point-symmetric pair of identical capsules in
a flow odd about the pair centre (simple shear, free space): capsule 2 is
the reflection x₂ = 2c − x₁ with forces F₂ = −F₁, so only capsule 1 is
solved.  A scene only says what is there; :class:`bie.solver.Solver`
advances it.
"""
from __future__ import annotations

import numpy as np

from ..capsule import Capsule
from ..greens import Green, free_space
from ..mesh import measures
from ..quadrature import QuadratureOptions, SingleLayer

#: default gap (in a) beyond which partners interact through point forces
FAR_GAP = 1.0


class Scene:
    """Capsules in the flow ``flow`` with the Green's function ``green``."""

    def __init__(self, capsules: list[Capsule], flow, green: Green | None = None,
                 quadrature: QuadratureOptions | None = None, far_gap: float = FAR_GAP,
                 repulsion=None):
        if not capsules:
            raise ValueError("a scene needs at least one capsule")
        self.capsules = list(capsules)
        self.flow = flow
        self.green = green or free_space()
        self.single_layer = SingleLayer(self.green, quadrature)
        self.far_gap = float(far_gap)
        self.far_evaluations = 0
        self.near_evaluations = 0
        #: optional :class:`bie.repulsion.Repulsion` added to the membrane forces
        self.repulsion = repulsion
        self.repulsion_events = 0

    def _interaction(self, xi, faces_i, xj, faces_j, fn_j, tr_j) -> np.ndarray:
        """Velocity at the nodes xi (of the surface faces_i) due to the surface (xj, faces_j)."""
        u, near = self.green.partner_velocity(self.single_layer, xi, faces_i, xj, faces_j,
                                              fn_j, tr_j, self.far_gap)
        self.near_evaluations += near
        self.far_evaluations += not near
        return u

    def _forces(self, capsule, x, extra=None):
        """(nodal forces, tractions) of one capsule, with ``extra`` nodal forces added."""
        fn, _ = capsule.membrane.forces(x)
        if extra is not None:
            fn = fn + extra
        return fn, fn / measures(x, capsule.faces).node_areas[:, None]

    def _repulsion(self, xs, capsules):
        """The repulsion's nodal forces on each of ``xs`` (None each without one)."""
        if self.repulsion is None:
            return [None] * len(xs)
        extra, events = self.repulsion.forces(xs, [1.0 / c.ca for c in capsules])
        self.repulsion_events += events
        return extra

    def begin_step(self, t: float | None = None, dt: float | None = None) -> None:
        """A time step from ``t`` by ``dt`` begins: the Green's function may drop what it
        held for the last."""
        self.green.begin_step(t, dt)

    def begin_stage(self, offset: float) -> None:
        """The next evaluation is the stage at time ``offset`` into the step."""
        self.green.begin_stage(offset)

    def history(self) -> dict:
        """What the scene carries from one step to the next (arrays by name) for a checkpoint:
        its Green's function's."""
        return self.green.history()

    def restore_history(self, arrays: dict) -> None:
        """Take back what :meth:`history` gave (a checkpoint's; empty: nothing carried)."""
        self.green.restore_history(arrays)

    def velocities(self, xs: list[np.ndarray]) -> list[np.ndarray]:
        """Membrane velocity of every capsule at the positions ``xs``."""
        extra = self._repulsion(xs, self.capsules)
        surfaces = [(x, c.faces, *self._forces(c, x, e))
                    for c, x, e in zip(self.capsules, xs, extra)]
        induced, near, far = self.green.induced(self.single_layer, surfaces, self.far_gap)
        self.near_evaluations += near
        self.far_evaluations += far
        return [self.flow.velocity(x) + u for x, u in zip(xs, induced)]


class SymmetricPair(Scene):
    """Two identical capsules, point-symmetric about ``center``; only capsule 1 is solved."""

    def __init__(self, capsule: Capsule, flow, quadrature: QuadratureOptions | None = None,
                 far_gap: float = FAR_GAP, center=(0.0, 0.0, 0.0), repulsion=None):
        super().__init__([capsule], flow, free_space(), quadrature, far_gap, repulsion)
        self.center = np.asarray(center, dtype=float)

    def partner(self, x: np.ndarray) -> np.ndarray:
        return 2.0 * self.center - x

    def velocities(self, xs):
        (x,) = xs
        c = self.capsules[0]
        # the partner's nodes repel capsule 1's (and by symmetry the reverse)
        fn, tr = self._forces(c, x, self._repulsion([x, self.partner(x)], [c, c])[0])
        u = self.flow.velocity(x) + self.single_layer.velocity(x, c.faces, tr)
        # the partner's surface is the reflection; reflection keeps the orientation
        # of a closed surface's triangles outward only after reversing them
        u += self._interaction(x, c.faces, self.partner(x), c.faces[:, ::-1].copy(), -fn, -tr)
        return [u]
