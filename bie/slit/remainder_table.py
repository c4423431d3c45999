"""The periodic slit for one capsule: the smooth remainder of G_slit tabulated near it.

For a scene of one capsule the GGEM sum of :class:`bie.slit.green.PeriodicSlit` spends
almost all its time on the grid (spreading, wall data, solve: 21 of 24 ms an
evaluation at nsub 2 in the 2H box), a fixed cost that 162 nodes do not need.
This variant splits the slit's Green's function instead as

    G_slit(x, x') = S(x − x') + I_0(x, x') + I_H(x, x') + T(x, x'),

S the Stokeslet and I_w the Blake (1971) image system of the wall y = w alone
(:class:`bie.greens.BlakeWall`: S + I_w vanishes on that wall).  T then solves
the homogeneous Stokes equations in the slit with the wall values −I_H on y = 0
and −I_0 on y = H, whose singularities (the mirror points of x' in the *other*
wall, at distance ≥ H from the fluid) are far: T is smooth on the scale of H
over the whole slit, x = x' included.  By the x–z translation invariance of the
periodic slit it depends on (x − x', y, y', z − z') only.

T is interpolated on a product Chebyshev grid (first kind, ``degree`` nodes per
axis; Berrut & Trefethen, SIAM Rev. 46, 501, 2004, for the barycentric form)
over a box about the capsule, x and x' both in it:

    T(x, x')·F ≈ Σ_{abc} ℓ_a(x) ℓ_b(y) ℓ_c(z) Σ_{def} K_{abc,def} ℓ_d(x') ℓ_e(y') ℓ_f(z') F,

with K_{abc,def} = T(x_a − x_d, y_b, y_e, z_c − z_f) from ``degree × 3`` GGEM
solves (one source at each Chebyshev height y_e and direction, targets at all
node differences in x and z and all heights), less S, I_0 and I_H in closed
form; the GGEM's regular part (G_slit − S)(x', x') serves the coincident
targets.  The velocity of the capsule is then

    u = Q(S) + Q(I_0) + Q(I_H) + Σ_n T(x, x_n) F_n,

the singular Stokeslet and both walls' images integrated by the surface
quadrature (as :meth:`PeriodicSlit.induced` does with ``wall_gap`` = ∞) and T by
the nodal rule, as the GGEM sum takes it there: the same discretisation, T
evaluated by interpolation instead of Ewald summation.  Measured (2H box,
y0 = 1.25, box half-width 1.6, tol 1e-8): the interpolant's largest error over
random pairs is 1e-4 (4 nodes), 4e-7 (6), 3e-9 (8) of max |T|; max |T| is a fifth
of the Stokeslet's at distance 2, and the capsule's velocity errs far less (see
:data:`DEGREE`).

The box moves with the capsule in x and z (its centre is the middle of the
nodes' bounding box at each evaluation); when the capsule outgrows it, or a
node leaves its heights, the table is rebuilt about the nodes (counted in
:attr:`TabulatedSlit.builds`).
"""
from __future__ import annotations

import math
import time

import numpy as np

from .. import _kernels as K
from . import _kernels as KS
from .chebyshev import first_kind_points, first_kind_weights
from .green import PeriodicSlit

#: Chebyshev nodes per axis of the table for a GGEM tolerance ≥ 1e-7 (below it: 8).
#: Measured, one nsub-2 capsule at y0 = 1.25, the table built at tol 1e-8: the capsule's
#: velocity within 6.8e-7 (4 nodes), 4e-8 (5), 5.6e-9 (6, the build's own floor) of the GGEM
#: at tol 1e-8, relative to the largest induced velocity
DEGREE = 5


def degree_for(tol: float) -> int:
    """The table degree for a GGEM tolerance (:data:`DEGREE`, or 8 below 1e-7)."""
    return DEGREE if tol >= 1e-7 else 8


#: the box: the nodes' bounding box widened by this on every side (units of a)
MARGIN = 0.3
#: the loosest GGEM tolerance a table is built at: its ~20 solves are made once, and the
#: GGEM's error at the scene's tolerance would otherwise stay in every evaluation
#: (measured, nsub 1 at y0 = 1.6, v_m relative to tol 1e-7: table built at 1e-4 +1.9e-4,
#: GGEM sum at 1e-4 +6.8e-5, table built at 1e-7 −6.7e-6)
BUILD_TOL = 1e-6


class RemainderTable:
    """T = G_slit − S − I_0 − I_H interpolated over one box (see the module docstring).

    Parameters
    ----------
    slit : the periodic slit whose GGEM sum gives T at the nodes
    half : the box's half-width in x and z, about a centre (cx, cz) that the points
        bring along (T depends on x − x′ and z − z′ only: the box moves with the capsule)
    ylo, yhi : its extent in y (inside the slit)
    degree : Chebyshev nodes per axis
    """

    def __init__(self, slit: PeriodicSlit, half: float, ylo: float, yhi: float,
                 degree: int = DEGREE):
        if degree < 2:
            raise ValueError(f"table degree must be ≥ 2, got {degree}")
        if not (0 < half < 0.5 * min(slit.lx, slit.lz)):
            raise ValueError(f"table half-width {half:.3g} must be in (0, half the period "
                             f"{0.5 * min(slit.lx, slit.lz):.3g}): enlarge the box or use the GGEM sum")
        if not (0 < ylo < yhi < slit.h):
            raise ValueError(f"table heights [{ylo:.3g}, {yhi:.3g}] must lie inside the slit")
        self.half, self.ylo, self.yhi, self.degree = float(half), float(ylo), float(yhi), degree
        # the nodes in x (relative to the centre), y and z (as x)
        self._nodes = (first_kind_points(degree, -half, half), first_kind_points(degree, ylo, yhi),
                       first_kind_points(degree, -half, half))
        self._weights = first_kind_weights(degree)
        self.matrix = self._build(slit)

    def _build(self, slit: PeriodicSlit) -> np.ndarray:
        p = self.degree
        xn, yn, _ = self._nodes
        diff = np.round(xn[:, None] - xn[None, :], 13)      # x_a − x_d (= z_c − z_f)
        dset = np.unique(diff)
        idx = np.searchsorted(dset, diff)
        gx, gy, gz = np.meshgrid(dset, yn, dset, indexing="ij")
        x0, z0 = 0.5 * slit.lx, 0.5 * slit.lz
        targets = np.ascontiguousarray(np.stack([x0 + gx.ravel(), gy.ravel(), z0 + gz.ravel()], 1))
        nd = dset.size
        tab = np.empty((nd, p, nd, p, 3, 3))                 # (x − x', y, z − z', y', i, j)
        origin = np.nonzero(np.abs(gx.ravel()) + np.abs(gz.ravel()) == 0.0)[0]
        for e, ys in enumerate(yn):
            src = np.array([[x0, ys, z0]])
            own = np.full(targets.shape[0], -1, dtype=np.int64)
            own[origin[np.abs(targets[origin, 1] - ys) == 0.0]] = 0
            for j in range(3):
                f = np.zeros((1, 3))
                f[0, j] = 1.0
                u = slit.point_forces(targets, src, f, own)     # own target: G_slit − S
                s = np.zeros_like(targets)
                K.stokeslet_point_forces(targets, own, src, f, s)
                u -= s
                for wall in (0.0, slit.h):
                    b = np.zeros_like(targets)
                    K.blake_image_point_forces(wall, targets, src, f, b)
                    u -= b
                tab[:, :, :, e, :, j] = u.reshape(nd, p, nd, 3)
        # K[(a, b, c, i), (d, e, f, j)] = T(x_a − x_d, y_b, z_c − z_f, y_e)_ij
        full = tab[idx][:, :, :, idx]                       # (a, d, b, c, f, e, i, j)
        n = 3 * p ** 3
        return np.ascontiguousarray(full.transpose(0, 2, 3, 6, 1, 5, 4, 7).reshape(n, n))

    def contains(self, x, centre) -> bool:
        """Whether every point of x (n, 3) lies in the box about ``centre`` (cx, cz)."""
        cx, cz = centre
        return bool(np.all(np.abs(x[:, 0] - cx) <= self.half)
                    and np.all(np.abs(x[:, 2] - cz) <= self.half)
                    and x[:, 1].min() >= self.ylo and x[:, 1].max() <= self.yhi)

    def bases(self, x, centre):
        """(ℓ(x), ℓ(y), ℓ(z)), each (n, p): the Chebyshev basis of the points x (n, 3) of the
        box about ``centre`` (cx, cz)."""
        shift = np.array([centre[0], 0.0, centre[1]])
        rel = np.ascontiguousarray((x - shift).T)
        out = []
        for axis in range(3):
            b = np.empty((x.shape[0], self.degree))
            KS.cheb_basis(rel[axis], self._nodes[axis], self._weights, b)
            out.append(b)
        return out

    def apply(self, targets, sources, forces, centre=None, target_bases=None,
              source_bases=None) -> np.ndarray:
        """Σ_s T(x_t, x_s)·F_s (8πμ u) for points in the box about ``centre`` (or with
        their bases from :meth:`bases`)."""
        tb = self.bases(targets, centre) if target_bases is None else target_bases
        sb = self.bases(sources, centre) if source_bases is None else source_bases
        out = np.empty((tb[0].shape[0], 3))
        KS.table_apply(*sb, np.ascontiguousarray(forces, dtype=float), self.matrix, *tb, out)
        return out


class TabulatedSlit(PeriodicSlit):
    """The periodic slit whose scenes of one capsule take T from a :class:`RemainderTable`.

    The constructor's arguments are :class:`PeriodicSlit`'s (``wall_gap`` is ∞: both
    walls' images are integrated by the quadrature, so the table holds only T), with
    ``degree`` (Chebyshev nodes per axis) and ``margin`` (the box about the nodes).
    The tables are built by the GGEM at ``min(tol, BUILD_TOL)`` (:data:`BUILD_TOL`);
    ``degree`` None: :func:`degree_for` that tolerance; a smaller one is refused.
    Everything but :meth:`induced` of one surface is the GGEM's (``point_forces``,
    ``tensor``, several capsules).
    """

    name = "slit"

    def __init__(self, lx, h, lz, tol=None, settings=None, workers=1, density=None,
                 degree: int | None = None, margin: float = MARGIN):
        super().__init__(lx, h, lz, tol=tol, settings=settings, workers=workers, density=density)
        if not margin > 0:
            raise ValueError(f"table margin must be > 0, got {margin!r}")
        self.build_tol = min(self.tol, BUILD_TOL)
        need = degree_for(self.build_tol)
        if degree is not None and degree < need:
            raise ValueError(f"table degree {degree} is too coarse for tol {self.build_tol:g}: "
                             f"need ≥ {need}")
        self.degree, self.margin = int(degree or need), float(margin)
        self._density = density
        self._builder = None        # the GGEM at build_tol (self when that is tol)
        self.table: RemainderTable | None = None
        #: how many tables were built (the first, and one each time a node left the box)
        self.builds = 0
        self.timings["table"] = 0.0

    def __repr__(self):
        return super().__repr__().replace("PeriodicSlit(", "TabulatedSlit(", 1)[:-1] + \
            f", table degree={self.degree})"

    @staticmethod
    def _centre(x):
        """The box's centre in x and z: the middle of the nodes' bounding box."""
        lo, hi = x.min(axis=0), x.max(axis=0)
        return 0.5 * (lo[0] + hi[0]), 0.5 * (lo[2] + hi[2])

    def _table_for(self, x) -> RemainderTable:
        lo, hi = x.min(axis=0), x.max(axis=0)
        half = 0.5 * max(hi[0] - lo[0], hi[2] - lo[2]) + self.margin
        # y: the margin, but no nearer a wall than half the nodes' own distance to it
        ylo = max(lo[1] - self.margin, 0.5 * lo[1])
        yhi = min(hi[1] + self.margin, self.h - 0.5 * (self.h - hi[1]))
        self.builds += 1
        if self._builder is None:
            self._builder = (self if self.build_tol == self.tol else
                             PeriodicSlit(self.lx, self.h, self.lz, tol=self.build_tol,
                                          density=self._density, workers=self._workers))
        return RemainderTable(self._builder, half, ylo, yhi, self.degree)

    def induced(self, single_layer, surfaces, far_gap: float):
        if len(surfaces) != 1:
            return super().induced(single_layer, surfaces, far_gap)
        from ..greens import BlakeWall

        x, faces, f_n, tr = surfaces[0]
        self.check_inside(x, "capsule 0: a node")
        clock = time.perf_counter()
        centre = self._centre(x)
        if self.table is None or not self.table.contains(x, centre):
            self.table = self._table_for(x)
        b = self.table.bases(x, centre)
        u_t = self.table.apply(x, x, f_n, target_bases=b, source_bases=b)
        clock = self._tick("table", clock)
        stokes = self._stokeslet_layer(single_layer.options)
        rule = stokes.rule(x, faces, tr)
        u = stokes.layer(rule)
        clock = self._tick("self", clock)
        img = np.zeros_like(x)
        for wall in (0.0, self.h):
            BlakeWall(wall).add_regular(rule, x, img)
        self._tick("wall_images", clock)
        return [u + (img + u_t) / (8.0 * math.pi)], 0, 0
