"""Green's functions of Stokes flow: the free-space Stokeslet and the Blake wall tensor.

The velocity at x due to a point force F at x_s is u_i = G_ij(x, x_s) F_j / (8πμ).

* Free space (Oseen–Burgers Stokeslet): with r = x − x_s,
  ``S_ij(r) = δ_ij/r + r_i r_j/r³``.
* No-slip plane wall y = w (Blake 1971, "A note on the image system for a
  Stokeslet in a no-slip boundary"): source at height h = y_s − w, image
  x_s* = (x_s, 2w − y_s, z_s), R = x − x_s*, M = diag(1, −1, 1),
  ``P_ik(R) = δ_ik/R³ − 3 R_i R_k/R⁵``::

      G_ij = S_ij(r) − S_ij(R) + 2h² P_ik(R) M_kj − 2h M_jk ∂S_iy(R)/∂R_k.

  G vanishes for x on the wall, is divergence-free in x, satisfies
  G_ij(x, y) = G_ji(y, x), and its self-image h·(G − S) at x = x_s is
  diag(−3/4, −3/2, −3/4): the Lorentz mobility corrections 1 − 9a/(16h)
  parallel and 1 − 9a/(8h) normal to the wall.

Each geometry is one class with the same interface, :class:`Green` (as
bempp-cl keeps kernels apart from its quadrature driver and pystokes keeps one
module per geometry with identical methods):

* ``tensor(x0, xs)`` — the 3×3 tensor (plain-NumPy reference);
* ``dot(x0, xs, f)`` and ``point_forces(targets, sources, forces)`` — the
  numba evaluations (paired points, sums over point forces);
* ``add_regular(rule, targets, out)`` — the integral of the regular remainder
  G − S over one surface (the quadrature driver integrates the singular
  Stokeslet part itself, with the singular and nearly-singular rules);
* ``regular_np(x0, xs, f)``, ``regular_singular_point(x0)`` — the NumPy
  reference of the remainder and the point about which it is nearly singular;
* ``induced(single_layer, surfaces, far_gap)`` — the velocity every surface
  induces on every other, the scene-level sum.  The default is the pairwise
  sum (own surface and near partners by quadrature, far partners by point
  forces); a geometry with a fast summation (the periodic slit) overrides it.

The quadrature and the scenes take a Green's function and never ask which one
it is.
"""
from __future__ import annotations

import numpy as np

from . import _kernels as K


def _paired(*arrays):
    shape = np.broadcast_shapes(*(np.shape(a) for a in arrays))
    return [np.ascontiguousarray(np.broadcast_to(a, shape), dtype=float).reshape(-1, 3)
            for a in arrays]


def bounding_gap(xa, xb, faces_a, faces_b) -> float:
    """Gap between the bounding spheres (about the centroids) of two surfaces."""
    from .mesh import centroid

    ca, cb = centroid(xa, faces_a), centroid(xb, faces_b)
    ra = np.linalg.norm(xa - ca, axis=1).max()
    rb = np.linalg.norm(xb - cb, axis=1).max()
    return float(np.linalg.norm(ca - cb) - ra - rb)


class Green:
    """Interface of a Green's function of Stokes flow (the free-space Stokeslet itself)."""

    name = "free"

    # ---- evaluation (numba) -------------------------------------------------
    def dot(self, x0, xs, f) -> np.ndarray:
        """G(x0[p], xs[p])·f[p] for paired arrays of points, shape (P, 3)."""
        x0, xs, f = _paired(x0, xs, f)
        out = np.empty_like(x0)
        self._apply_pairs(x0, xs, f, out)
        return out

    def point_forces(self, targets, sources, forces) -> np.ndarray:
        """Σ_s G(targets[t], sources[s])·forces[s]  (no 1/8π), shape (T, 3)."""
        targets = np.ascontiguousarray(targets, dtype=float)
        out = np.empty_like(targets)
        self._point_forces(targets, np.ascontiguousarray(sources, dtype=float),
                           np.ascontiguousarray(forces, dtype=float), out)
        return out

    def add_regular(self, rule, targets, out) -> None:
        """Add Σ_e ∫_e (G − S)(target, x)·f dS over the surface of ``rule`` (no 1/8π)."""

    def begin_step(self, t: float | None = None, dt: float | None = None) -> None:
        """A time step from ``t`` by ``dt`` begins (a Green's function that holds a part for
        the step drops it)."""

    def begin_stage(self, offset: float) -> None:
        """The next evaluation is the stage at time ``offset`` into the step."""

    def history(self) -> dict:
        """What it carries from one step to the next, as arrays by name (none)."""
        return {}

    def restore_history(self, arrays: dict) -> None:
        """Take back what :meth:`history` gave."""

    def induced(self, single_layer, surfaces, far_gap: float):
        """Velocity induced on every surface by all of them (pairwise sum).

        ``surfaces``: list of (x, faces, nodal forces, tractions).  Own surface
        and partners within ``far_gap`` (bounding-sphere gap): the single-layer
        quadrature; farther partners: their nodal point forces.  Returns the
        list of velocities (with the 1/8π) and the counts (near, far) of
        partner evaluations.
        """
        out, near = [], 0
        for i, (xi, fi, _, ti) in enumerate(surfaces):
            u = single_layer.velocity(xi, fi, ti)
            for j, (xj, fj, nj, tj) in enumerate(surfaces):
                if j != i:
                    du, is_near = self.partner_velocity(single_layer, xi, fi, xj, fj, nj, tj,
                                                        far_gap)
                    u += du
                    near += is_near
            out.append(u)
        pairs = len(surfaces) * (len(surfaces) - 1)
        return out, near, pairs - near

    def partner_velocity(self, single_layer, xi, faces_i, xj, faces_j, fn_j, tr_j,
                         far_gap: float):
        """Velocity at the nodes xi due to surface j, and whether it was near (quadrature)."""
        if bounding_gap(xi, xj, faces_i, faces_j) > far_gap:
            return self.point_forces(xi, xj, fn_j) / (8.0 * np.pi), False
        return single_layer.velocity(xj, faces_j, tr_j, targets=xi), True

    # ---- references (NumPy) -------------------------------------------------
    def tensor(self, x0, xs) -> np.ndarray:
        """The tensor G_ij(x0, xs), shape (..., 3, 3) (plain-NumPy reference)."""
        return stokeslet_tensor(np.asarray(x0) - np.asarray(xs))

    def regular_np(self, x0, xs, f):
        """(G − S)(x0, xs)·f, or None where G is the Stokeslet (NumPy reference)."""
        return None

    def regular_singular_point(self, x0):
        """The point about which G − S is nearly singular (None: nowhere)."""
        return None

    # ---- kernels ------------------------------------------------------------
    def _apply_pairs(self, x0, xs, f, out):
        K.stokeslet_apply_pairs(x0, xs, f, out)

    def _point_forces(self, targets, xs, fw, out):
        K.stokeslet_point_forces(targets, np.full(targets.shape[0], -1, dtype=np.int64), xs, fw,
                                 out)

    def __repr__(self):
        return f"{type(self).__name__}()"


class FreeSpace(Green):
    """The free-space Stokeslet S_ij = δ_ij/r + r_i r_j/r³ (Oseen–Burgers)."""


class BlakeWall(Green):
    """The Blake (1971) tensor of a no-slip plane wall y = ``wall`` (fluid above it)."""

    name = "blake"

    def __init__(self, wall: float = 0.0):
        self.wall = float(wall)

    def add_regular(self, rule, targets, out) -> None:
        K.blake_image_layer(self.wall, targets, rule.x, rule.f, rule.faces, rule.qx, rule.qf,
                            rule.cen, rule.rad, rule.area, rule.bary, rule.w, rule.near,
                            rule.max_level, out)

    def tensor(self, x0, xs) -> np.ndarray:
        return blake_tensor(x0, xs, self.wall)

    def regular_np(self, x0, xs, f):
        return blake_image_np(x0, xs, f, self.wall)

    def regular_singular_point(self, x0):
        return np.asarray(x0, float) * np.array([1.0, -1.0, 1.0]) + \
            np.array([0.0, 2.0 * self.wall, 0.0])

    def _apply_pairs(self, x0, xs, f, out):
        K.blake_apply_pairs(self.wall, x0, xs, f, out)

    def _point_forces(self, targets, xs, fw, out):
        K.blake_point_forces(self.wall, targets, xs, fw, out)

    def __eq__(self, other):
        return isinstance(other, BlakeWall) and other.wall == self.wall

    def __hash__(self):
        return hash(("blake", self.wall))

    def __repr__(self):
        return f"BlakeWall(wall={self.wall!r})"


FREE_SPACE = FreeSpace()


def free_space() -> Green:
    """The free-space Stokeslet."""
    return FREE_SPACE


def blake(wall: float = 0.0) -> Green:
    """The Blake tensor of a no-slip plane wall y = ``wall`` (fluid above it)."""
    return BlakeWall(wall)


# --------------------------------------------------------- NumPy references
def stokeslet_tensor(r) -> np.ndarray:
    """S_ij(r) = δ_ij/|r| + r_i r_j/|r|³, shape (..., 3, 3)."""
    r = np.asarray(r, dtype=float)
    rn = np.linalg.norm(r, axis=-1)[..., None, None]
    return np.eye(3) / rn + r[..., :, None] * r[..., None, :] / rn**3


def _dstokeslet(r) -> np.ndarray:
    """∂S_ij/∂r_k, shape (..., 3, 3, 3) with index order (i, j, k)."""
    r = np.asarray(r, dtype=float)
    rn = np.linalg.norm(r, axis=-1)[..., None, None, None]
    eye = np.eye(3)
    ri = r[..., :, None, None]
    rj = r[..., None, :, None]
    rk = r[..., None, None, :]
    return (-eye[:, :, None] * rk / rn**3 + (eye[:, None, :] * rj + ri * eye[None, :, :]) / rn**3
            - 3.0 * ri * rj * rk / rn**5)


def blake_tensor(x0, xs, wall: float = 0.0) -> np.ndarray:
    """Blake (1971) tensor G_ij(x0, xs) for the wall y = ``wall``, shape (..., 3, 3)."""
    return stokeslet_tensor(np.asarray(x0, float) - np.asarray(xs, float)) + \
        blake_image_tensor(x0, xs, wall)


def blake_image_tensor(x0, xs, wall: float = 0.0) -> np.ndarray:
    """The image system G − S of the Blake tensor, shape (..., 3, 3).

    Written term by term from the formula in the module docstring (the numba
    kernel uses a contracted form; the tests compare the two).  It is regular
    at x0 = xs.
    """
    x0 = np.asarray(x0, dtype=float)
    xs = np.asarray(xs, dtype=float)
    h = (xs[..., 1] - wall)[..., None, None]
    img = xs * np.array([1.0, -1.0, 1.0]) + np.array([0.0, 2.0 * wall, 0.0])
    rr = x0 - img
    m = np.diag([1.0, -1.0, 1.0])
    rn = np.linalg.norm(rr, axis=-1)[..., None, None]
    p = np.eye(3) / rn**3 - 3.0 * rr[..., :, None] * rr[..., None, :] / rn**5
    ds = _dstokeslet(rr)[..., :, 1, :]          # ∂S_iy/∂R_k, (i, k)
    return (-stokeslet_tensor(rr) + 2.0 * h**2 * p @ m
            - 2.0 * h * np.einsum("jk,...ik->...ij", m, ds))


def stokeslet_dot_np(r, f) -> np.ndarray:
    """S(r)·f for arrays of r and f, shape (..., 3) (NumPy reference)."""
    return np.einsum("...ij,...j->...i", stokeslet_tensor(r), f)


def blake_image_np(x0, xs, f, wall: float = 0.0) -> np.ndarray:
    """(G_Blake − S)(x0, xs)·f, shape (..., 3) (NumPy reference)."""
    return np.einsum("...ij,...j->...i", blake_image_tensor(x0, xs, wall), f)
