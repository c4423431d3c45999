"""Short-range repulsion between membranes and between a membrane and a wall.

Boundary-integral suspension codes keep nearly touching membranes apart with a
short-range pairwise force that vanishes beyond a small gap (e.g. Kumar &
Graham 2012; Zhao, Isfahani, Olson & Freund 2010).  Here it is the exact
gradient of a node-pair energy, so it conserves momentum and does no work on
rigid motions:

    E_ij = (K d0 / 3) (1 − d_ij/d0)³,   d_ij < d0,
    F_i  = −∂E/∂x_i = K (1 − d_ij/d0)² (x_i − x_j)/d_ij,

for nodes i, j of *different* capsules (minimum image in x and z when a
period is given), and the same law with d the node's distance to a wall and
the force along the wall normal.  K = ε G Ā: ε dimensionless (``strength``),
G = 1/Ca the membrane's shear modulus (the mean of the two capsules' for a
pair), Ā = 4π/N_nodes the rest area per node, so the force per node area is
ε G (1 − d/d0)² — a membrane tension's worth at contact.  ``gap`` = d0 is
the range (default 0.1 a); beyond it nothing acts.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np


def periods(period):
    """(Lx, Lz) of a box periodic in x and z from one length (Lx = Lz) or a pair; None stays None."""
    if period is None:
        return None
    px, pz = (period, period) if np.ndim(period) == 0 else period
    return float(px), float(pz)


def node_tree(pts, period=None):
    """A k-d tree of points, periodic in x and z with ``period`` (Lx = Lz, or (Lx, Lz); None:
    free space).

    Coordinates are wrapped into the box for the tree; y is not periodic (its
    tree period is far larger than any separation queried).
    """
    from scipy.spatial import cKDTree

    if period is None:
        return cKDTree(pts)
    px, pz = periods(period)
    w = np.array(pts, dtype=float)
    w[:, 0] %= px
    w[:, 2] %= pz
    ymax = float(np.abs(w[:, 1]).max()) * 4 + 10.0
    return cKDTree(w, boxsize=[px, ymax, pz])


def node_pairs(pts, owner, d0, period=None):
    """The node pairs (i < j, shape (P, 2)) of different ``owner`` nearer than ``d0``,
    minimum image in x and z with ``period`` (a cell list: :func:`bie._kernels.close_pairs`)."""
    from . import _kernels as K

    px, pz = periods(period) or (0.0, 0.0)
    return K.close_pairs(np.ascontiguousarray(pts, dtype=float),
                         np.ascontiguousarray(owner, dtype=np.int64), float(d0), px, pz,
                         period is not None)


def minimum_image(r, period=None):
    """Separations r (…, 3) reduced to the minimum image in x and z (``period``: Lx = Lz, or
    (Lx, Lz))."""
    if period is not None:
        px, pz = periods(period)
        r[..., 0] -= px * np.round(r[..., 0] / px)
        r[..., 2] -= pz * np.round(r[..., 2] / pz)
    return r


@dataclasses.dataclass(frozen=True)
class Repulsion:
    """Node-pair and node-wall repulsion of range ``gap`` and strength ``strength`` (ε)."""

    gap: float = 0.1
    strength: float = 1.0
    walls: tuple = ()                 # wall heights y (fluid between them)
    period: float | tuple | None = None   # Lx = Lz, or (Lx, Lz), for the minimum image; None: free space

    def __post_init__(self):
        if not (self.gap > 0 and np.isfinite(self.gap)):
            raise ValueError(f"repulsion gap must be > 0, got {self.gap!r}")
        if not (self.strength >= 0 and np.isfinite(self.strength)):
            raise ValueError(f"repulsion strength must be ≥ 0, got {self.strength!r}")

    def forces(self, xs, moduli):
        """Nodal forces (list like ``xs``) and the number of node pairs/walls in range.

        ``moduli``: the shear modulus G = 1/Ca of each capsule.
        """
        out = [np.zeros_like(x) for x in xs]
        if self.strength == 0 or not xs:
            return out, 0
        k = [self.strength * g * 4.0 * math.pi / x.shape[0] for g, x in zip(moduli, xs)]
        d0 = self.gap
        events = 0
        if len(xs) > 1:
            pts = np.concatenate(xs)
            owner = np.repeat(np.arange(len(xs)), [x.shape[0] for x in xs])
            start = np.concatenate([[0], np.cumsum([x.shape[0] for x in xs])])
            pairs = node_pairs(pts, owner, d0, self.period)
            if pairs.size:
                i, j = pairs[:, 0], pairs[:, 1]
                r = minimum_image(pts[i] - pts[j], self.period)
                d = np.linalg.norm(r, axis=1)
                kk = 0.5 * (np.array(k)[owner[i]] + np.array(k)[owner[j]])
                f = (kk * (1.0 - d / d0) ** 2 / d)[:, None] * r
                flat = np.zeros_like(pts)
                np.add.at(flat, i, f)
                np.add.at(flat, j, -f)
                for c in range(len(xs)):
                    out[c] += flat[start[c]:start[c + 1]]
                events += int(pairs.shape[0])
        for c, x in enumerate(xs):
            for wall in self.walls:
                d = np.abs(x[:, 1] - wall)
                near = d < d0
                if near.any():
                    sign = np.sign(x[near, 1] - wall)
                    out[c][near, 1] += sign * k[c] * (1.0 - d[near] / d0) ** 2
                    events += int(near.sum())
        return out, events

    def energy(self, xs, moduli) -> float:
        """The repulsion energy (for the tests: the forces are its exact gradient)."""
        k = [self.strength * g * 4.0 * math.pi / x.shape[0] for g, x in zip(moduli, xs)]
        d0, e = self.gap, 0.0
        for a in range(len(xs)):
            for b in range(a + 1, len(xs)):
                r = minimum_image(xs[a][:, None, :] - xs[b][None, :, :], self.period)
                d = np.linalg.norm(r, axis=-1)
                m = d < d0
                e += 0.5 * (k[a] + k[b]) * d0 / 3.0 * ((1.0 - d[m] / d0) ** 3).sum()
            for wall in self.walls:
                d = np.abs(xs[a][:, 1] - wall)
                m = d < d0
                e += k[a] * d0 / 3.0 * ((1.0 - d[m] / d0) ** 3).sum()
        return float(e)
