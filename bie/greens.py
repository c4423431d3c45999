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

Both kinds share one interface, :class:`Green`: a *local* singular part that
the quadrature treats with singular/nearly-singular rules (the Stokeslet) and
a *regular* remainder (nothing, or the image system).  A future periodic-slit
kernel (GGEM, Hernández-Ortiz et al. 2007) fits the same split.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from . import _kernels as K


@dataclasses.dataclass(frozen=True)
class Green:
    """A Green's function of Stokes flow, selected by ``kind`` in the kernels."""

    kind: int
    wall: float = 0.0
    name: str = "free"

    def dot(self, x0, xs, f) -> np.ndarray:
        """G(x0[p], xs[p])·f[p] for paired arrays of points, shape (P, 3) (numba)."""
        x0, xs, f = (np.ascontiguousarray(np.broadcast_to(a, np.broadcast_shapes(
            np.shape(x0), np.shape(xs), np.shape(f))), dtype=float).reshape(-1, 3)
            for a in (x0, xs, f))
        out = np.empty_like(x0)
        K.green_apply_pairs(self.kind, float(self.wall), x0, xs, f, out)
        return out

    def tensor(self, x0, xs) -> np.ndarray:
        """The tensor G_ij(x0, xs), shape (..., 3, 3) (plain-NumPy reference)."""
        if self.kind == K.FREE:
            return stokeslet_tensor(np.asarray(x0) - np.asarray(xs))
        return blake_tensor(x0, xs, self.wall)

    def point_forces(self, targets, sources, forces) -> np.ndarray:
        """Σ_s G(targets[t], sources[s])·forces[s]  (no 1/8π), shape (T, 3)."""
        targets = np.ascontiguousarray(targets, dtype=float)
        out = np.empty_like(targets)
        K.point_forces_velocity(self.kind, float(self.wall), targets,
                                np.ascontiguousarray(sources, dtype=float),
                                np.ascontiguousarray(forces, dtype=float), out)
        return out


FREE_SPACE = Green(K.FREE, 0.0, "free")


def free_space() -> Green:
    """The free-space Stokeslet."""
    return FREE_SPACE


def blake(wall: float = 0.0) -> Green:
    """The Blake tensor of a no-slip plane wall y = ``wall`` (fluid above it)."""
    return Green(K.BLAKE, float(wall), "blake")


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
