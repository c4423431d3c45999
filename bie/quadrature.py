"""Quadrature of the single-layer potential over flat triangles with linear traction.

    u(x0) = (1/8π) ∫_S G(x0, x)·f(x) dS(x)

is split element by element into three cases (Pozrikidis 1992, ch. 6;
Zhao, Isfahani, Olson & Freund 2010):

* **singular** — x0 is a vertex of the element: Duffy (1982) transform
  p(u, v) = x_a + u (x_b − x_a) + u v (x_c − x_b), dS = 2A u du dv, whose
  Jacobian cancels the 1/r singularity; tensor Gauss–Legendre of ``duffy_n``
  points per direction;
* **nearly singular** — x0 (or, for the wall image, its mirror image) lies
  within ``near`` circumradii of the element centroid: recursive subdivision
  into four until every piece is ``near`` of its own circumradii away (at most
  ``max_level`` levels), then the fixed rule on each piece;
* **regular** — the fixed Dunavant (1985) rule of degree ``order``.

The traction is interpolated linearly from the nodes.  The driver integrates
the Stokeslet S, the singular part shared by every geometry, with the numba
kernel ``_kernels.stokeslet_layer``; the Green's function adds its regular
remainder G − S (:meth:`bie.greens.Green.add_regular`, e.g. the Blake image
system with the same rules about the target's mirror image).  The driver never
asks which Green's function it has.  :func:`single_layer_reference` is the
plain-NumPy reference of the same algorithm used by the tests.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from . import _kernels as K
from .greens import Green, stokeslet_dot_np

# Dunavant (1985) symmetric rules: (barycentric points, weights summing to 1).
_D4 = (0.445948490915965, 0.223381589678011, 0.091576213509771, 0.109951743655322)
_D5 = (0.470142064105115, 0.132394152788506, 0.101286507323456, 0.125939180544827)


def _orbit3(a, wt):
    b = 1.0 - 2.0 * a
    return [(b, a, a), (a, b, a), (a, a, b)], [wt] * 3


def dunavant(order: int):
    """Dunavant rule exact for polynomials of degree ``order`` (1, 2, 4 or 5).

    Returns (bary (Q, 3), weights (Q,)), weights normalised to sum 1.
    """
    if order == 1:
        pts, wts = [(1 / 3, 1 / 3, 1 / 3)], [1.0]
    elif order == 2:
        pts, wts = _orbit3(1.0 / 6.0, 1.0 / 3.0)
    elif order == 4:
        p1, w1 = _orbit3(_D4[0], _D4[1])
        p2, w2 = _orbit3(_D4[2], _D4[3])
        pts, wts = p1 + p2, w1 + w2
    elif order == 5:
        p1, w1 = _orbit3(_D5[0], _D5[1])
        p2, w2 = _orbit3(_D5[2], _D5[3])
        pts, wts = [(1 / 3, 1 / 3, 1 / 3)] + p1 + p2, [0.225] + w1 + w2
    else:
        raise ValueError(f"Dunavant order must be 1, 2, 4 or 5, got {order!r}")
    return np.array(pts, dtype=float), np.array(wts, dtype=float)


def gauss01(n: int):
    """Gauss–Legendre nodes and weights on [0, 1]."""
    if n < 1:
        raise ValueError(f"Gauss order must be ≥ 1, got {n}")
    x, w = np.polynomial.legendre.leggauss(int(n))
    return 0.5 * (x + 1.0), 0.5 * w


@dataclasses.dataclass(frozen=True)
class QuadratureOptions:
    """Orders and thresholds of the single-layer quadrature."""

    order: int = 2          # Dunavant degree of the regular rule
    duffy_n: int = 4        # Gauss points per direction in the Duffy square
    near: float = 2.0       # nearly singular below near × circumradius
    max_level: int = 4      # subdivision depth limit

    def __post_init__(self):
        dunavant(self.order)
        if self.duffy_n < 1 or self.max_level < 0 or self.near <= 0:
            raise ValueError(f"invalid quadrature options {self}")


@dataclasses.dataclass(frozen=True)
class ElementRule:
    """One surface prepared for quadrature: nodes, tractions, fixed-rule points, options.

    ``qx``/``qf``: the fixed-rule points of every element and their weighted
    tractions (weight·area·f); ``cen``, ``rad``, ``area``: element centroids,
    circumradii and areas; ``bary``, ``w``, ``near``, ``max_level``: the rule
    and the adaptive-subdivision settings.  A Green's function integrates its
    regular remainder from these.
    """

    x: np.ndarray
    f: np.ndarray
    faces: np.ndarray
    qx: np.ndarray
    qf: np.ndarray
    cen: np.ndarray
    rad: np.ndarray
    area: np.ndarray
    bary: np.ndarray
    w: np.ndarray
    near: float
    max_level: int


class SingleLayer:
    """Single-layer operator of one triangulated surface, for a fixed Green's function.

    ``velocity(x, f, targets)`` evaluates (1/8π) ∫ G·f dS at the targets; a
    target that is a vertex of the surface is flagged by ``target_nodes``.
    """

    def __init__(self, green: Green, options: QuadratureOptions | None = None):
        self.green = green
        self.options = options or QuadratureOptions()
        self._bary, self._w = dunavant(self.options.order)
        self._gx, self._gw = gauss01(self.options.duffy_n)

    def rule(self, x, faces, f) -> ElementRule:
        """The fixed-rule points and element data of one surface with tractions ``f``."""
        x = np.ascontiguousarray(x, dtype=float)
        f = np.ascontiguousarray(f, dtype=float)
        ne, nq = faces.shape[0], self._bary.shape[0]
        qx = np.empty((ne * nq, 3))
        qf = np.empty((ne * nq, 3))
        cen = np.empty((ne, 3))
        rad = np.empty(ne)
        ar = np.empty(ne)
        K.element_rule(x, f, faces, self._bary, self._w, qx, qf, cen, rad, ar)
        return ElementRule(x, f, faces, qx, qf, cen, rad, ar, self._bary, self._w,
                           float(self.options.near), int(self.options.max_level))

    def velocity(self, x, faces, f, targets=None, target_nodes=None) -> np.ndarray:
        """(1/8π) ∫ G(target, x)·f(x) dS, shape (T, 3).

        Parameters
        ----------
        x, faces : the surface (nodes, triangles)
        f : (N, 3) traction at the nodes (force per area exerted on the fluid)
        targets : (T, 3) points; default: the surface's own nodes
        target_nodes : (T,) node index of each target on this surface, or −1.
        """
        return self.layer(self.rule(x, faces, f), targets, target_nodes)

    def layer(self, rule: ElementRule, targets=None, target_nodes=None) -> np.ndarray:
        """:meth:`velocity` of a surface already prepared by :meth:`rule`."""
        if targets is None:
            targets = rule.x
            target_nodes = np.arange(rule.x.shape[0])
        targets = np.ascontiguousarray(targets, dtype=float)
        if target_nodes is None:
            target_nodes = np.full(targets.shape[0], -1, dtype=np.int64)
        target_nodes = np.ascontiguousarray(target_nodes, dtype=np.int64)
        out = np.empty_like(targets)
        K.stokeslet_layer(targets, target_nodes, rule.x, rule.f, rule.faces, rule.qx, rule.qf,
                          rule.cen, rule.rad, rule.area, rule.bary, rule.w, self._gx,
                          self._gw, rule.near, rule.max_level, out)
        self.green.add_regular(rule, targets, out)
        return out / (8.0 * np.pi)


# ------------------------------------------------------------ NumPy reference
def _rule_on(tri, ftri, bary, w, fun):
    """Fixed rule over triangle ``tri`` (3, 3) with vertex tractions ``ftri``."""
    area = 0.5 * np.linalg.norm(np.cross(tri[1] - tri[0], tri[2] - tri[0]))
    return (w[:, None] * area * fun(bary @ tri, bary @ ftri)).sum(axis=0)


def _adaptive_np(tri, ftri, sing, bary, w, near, level, max_level, fun):
    c = tri.mean(axis=0)
    r = np.linalg.norm(tri - c, axis=1).max()
    if np.linalg.norm(sing - c) >= near * r or level >= max_level:
        return _rule_on(tri, ftri, bary, w, fun)
    m = 0.5 * (tri + np.roll(tri, -1, axis=0))        # midpoints 01, 12, 20
    fm = 0.5 * (ftri + np.roll(ftri, -1, axis=0))
    kids = [((0, 0), (1, 0), (1, 2)), ((1, 0), (0, 1), (1, 1)),
            ((1, 2), (1, 1), (0, 2)), ((1, 1), (1, 2), (1, 0))]
    src = (tri, m)
    fsrc = (ftri, fm)
    return sum(_adaptive_np(np.array([src[a][b] for a, b in k]),
                            np.array([fsrc[a][b] for a, b in k]),
                            sing, bary, w, near, level + 1, max_level, fun) for k in kids)


def single_layer_reference(green: Green, options: QuadratureOptions, x, faces, f,
                           targets, target_nodes) -> np.ndarray:
    """Plain-NumPy (slow) reference of :meth:`SingleLayer.velocity`."""
    bary, w = dunavant(options.order)
    gx, gw = gauss01(options.duffy_n)
    out = np.zeros((len(targets), 3))
    for t, (x0, node) in enumerate(zip(targets, target_nodes)):
        def local(s, fs, x0=x0):
            return stokeslet_dot_np(x0 - s, fs)

        def image(s, fs, x0=x0):
            return green.regular_np(x0, s, fs)

        mirror = green.regular_singular_point(x0)
        for tri_idx in faces:
            tri_idx = list(tri_idx)
            if node in tri_idx:
                k = tri_idx.index(node)
                tri_idx = tri_idx[k:] + tri_idx[:k]
            tri, ftri = x[tri_idx], f[tri_idx]
            c = tri.mean(axis=0)
            r = np.linalg.norm(tri - c, axis=1).max()
            if node >= 0 and tri_idx[0] == node:
                area = 0.5 * np.linalg.norm(np.cross(tri[1] - tri[0], tri[2] - tri[0]))
                uu, vv = np.meshgrid(gx, gx, indexing="ij")
                ww = np.outer(gw, gw) * 2.0 * area * uu
                lam = np.stack([1 - uu, uu * (1 - vv), uu * vv], axis=-1).reshape(-1, 3)
                out[t] += (ww.reshape(-1, 1) * local(lam @ tri, lam @ ftri)).sum(axis=0)
            elif np.linalg.norm(x0 - c) < options.near * r:
                out[t] += _adaptive_np(tri, ftri, x0, bary, w, options.near, 0,
                                       options.max_level, local)
            else:
                out[t] += _rule_on(tri, ftri, bary, w, local)
            if mirror is not None:
                if np.linalg.norm(mirror - c) < options.near * r:
                    out[t] += _adaptive_np(tri, ftri, mirror, bary, w, options.near, 0,
                                           options.max_level, image)
                else:
                    out[t] += _rule_on(tri, ftri, bary, w, image)
    return out / (8.0 * np.pi)
