"""Chebyshev points, differentiation, quadrature and barycentric interpolation for the slit.

Two families are used:

* **Gauss–Lobatto** points (the extrema, ends included) on [0, H]: the wall-normal
  collocation grid of :class:`bie.slit.grid_stokes.SlitStokes`,
  y_j = H (1 − cos(π j / n)) / 2, j = 0..n, with the first-derivative matrix
  (Trefethen, *Spectral Methods in MATLAB*, SIAM 2000, ch. 6), Clenshaw–Curtis
  weights (Trefethen 2000, ``clencurt``) and barycentric weights
  w_j = (−1)^j δ_j, δ_0 = δ_n = 1/2 (Berrut & Trefethen, SIAM Rev. 46, 501, 2004);
* **first-kind** points (the roots, ends excluded) on [lo, hi],
  x_k = (lo + hi)/2 + (hi − lo)/2 · cos((2k + 1)π / 2p), k = 0..p−1, with barycentric
  weights (−1)^k sin((2k + 1)π / 2p) (Berrut & Trefethen 2004): the interpolation
  nodes of :class:`bie.slit.remainder_table.RemainderTable`.

The barycentric evaluation for the first kind is the numba kernel
:func:`bie.slit._kernels.cheb_basis`; for Gauss–Lobatto, :func:`lobatto_interpolation`
here and the gather kernel.
"""
from __future__ import annotations

import numbers

import numpy as np

__all__ = ["lobatto_points", "lobatto_diff", "clenshaw_curtis_weights", "lobatto_weights",
           "lobatto_interpolation", "first_kind_points", "first_kind_weights"]


def check_degree(ny) -> int:
    """``ny`` as an int, refused (ValueError) unless a positive integer."""
    if not isinstance(ny, numbers.Integral) or isinstance(ny, bool) or ny < 1:
        raise ValueError(f"ny must be a positive integer, got {ny!r}")
    return int(ny)


def check_length(name: str, value) -> float:
    """``value`` as a float, refused (ValueError naming ``name``) unless positive and finite."""
    if (not isinstance(value, numbers.Real) or isinstance(value, bool)
            or not np.isfinite(value) or value <= 0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return float(value)


def lobatto_points(ny: int, H: float) -> np.ndarray:
    """Chebyshev–Gauss–Lobatto points mapped to [0, H], ascending.

    Parameters
    ----------
    ny : int
        Polynomial degree; there are ny + 1 points.
    H : float
        Slit width.

    Returns
    -------
    numpy.ndarray
        (ny+1,) points y_j = H (1 − cos(π j / ny)) / 2, with y_0 = 0 and
        y_ny = H exactly, symmetric about H/2 to rounding.
    """
    ny, H = check_degree(ny), check_length("H", H)
    j = np.arange(ny + 1)
    # sin form: y_j = H sin²(πj/(2ny)), symmetric and exact at the ends
    y = H * np.sin(0.5 * np.pi * j / ny) ** 2
    y[0], y[-1] = 0.0, H
    return y


def lobatto_diff(ny: int, H: float) -> np.ndarray:
    """First-derivative collocation matrix on :func:`lobatto_points` (ny, H).

    Trefethen's construction ("Spectral Methods in MATLAB", 2000, ch. 6) on
    s_j = cos(πj/ny) ∈ [−1, 1], with the diagonal from the negative-sum trick,
    mapped by y = H(1 − s)/2 (d/dy = −(2/H) d/ds).

    Parameters
    ----------
    ny : int
        Polynomial degree.
    H : float
        Slit width.

    Returns
    -------
    numpy.ndarray
        (ny+1, ny+1) matrix D with (D u)_i = u'(y_i) for every polynomial u of
        degree ≤ ny.
    """
    ny, H = check_degree(ny), check_length("H", H)
    j = np.arange(ny + 1)
    s = np.sin(0.5 * np.pi * (ny - 2 * j) / ny)          # = cos(πj/ny), symmetric
    c = np.where((j == 0) | (j == ny), 2.0, 1.0) * (-1.0) ** j
    ds = s[:, None] - s[None, :]
    d = np.outer(c, 1.0 / c) / (ds + np.eye(ny + 1))
    d -= np.diag(d.sum(axis=1))
    return -(2.0 / H) * d


def clenshaw_curtis_weights(ny: int, H: float) -> np.ndarray:
    """Clenshaw–Curtis quadrature weights on :func:`lobatto_points` (ny, H).

    Parameters
    ----------
    ny : int
        Polynomial degree.
    H : float
        Slit width.

    Returns
    -------
    numpy.ndarray
        (ny+1,) weights w with Σ w_j u(y_j) = ∫_0^H u dy for polynomials of
        degree ≤ ny (Trefethen 2000, ``clencurt``).
    """
    ny, H = check_degree(ny), check_length("H", H)
    theta = np.pi * np.arange(ny + 1) / ny
    w = np.zeros(ny + 1)
    inner = np.ones(ny - 1)
    if ny % 2 == 0:
        w[0] = w[ny] = 1.0 / (ny * ny - 1)
        for m in range(1, ny // 2):
            inner -= 2.0 * np.cos(2 * m * theta[1:-1]) / (4 * m * m - 1)
        inner -= np.cos(ny * theta[1:-1]) / (ny * ny - 1)
    else:
        w[0] = w[ny] = 1.0 / (ny * ny)
        for m in range(1, (ny - 1) // 2 + 1):
            inner -= 2.0 * np.cos(2 * m * theta[1:-1]) / (4 * m * m - 1)
    w[1:-1] = 2.0 * inner / ny
    return 0.5 * H * w


def lobatto_weights(ny: int) -> np.ndarray:
    """Barycentric weights of the ny+1 Chebyshev–Lobatto nodes: (−1)^j, halved at the ends
    (Berrut & Trefethen 2004)."""
    w = (-1.0) ** np.arange(ny + 1)
    w[0] *= 0.5
    w[-1] *= 0.5
    return w


def lobatto_interpolation(y_nodes, y_targets) -> np.ndarray:
    """Barycentric interpolation matrix from Chebyshev–Lobatto nodes to targets.

    Second (true) barycentric formula with the Chebyshev–Gauss–Lobatto weights
    w_j = (−1)^j δ_j, δ_0 = δ_n = 1/2, δ_j = 1 otherwise (Berrut & Trefethen,
    SIAM Rev. 46, 501, 2004); numerically stable also for targets close to a
    node, and exact (a unit row) for a target equal to a node.

    Parameters
    ----------
    y_nodes : array_like
        (n+1,) Chebyshev–Lobatto points of any interval, in either order (e.g.
        :func:`lobatto_points`).
    y_targets : array_like
        (T,) points where to interpolate (normally inside the interval).

    Returns
    -------
    numpy.ndarray
        (T, n+1) matrix P with P @ u(y_nodes) ≈ u(y_targets), exact for
        polynomials of degree ≤ n.

    Raises
    ------
    ValueError
        If the nodes are not Chebyshev–Lobatto points of their interval or an
        input is not finite.
    """
    nodes = np.asarray(y_nodes, dtype=float)
    targets = np.atleast_1d(np.asarray(y_targets, dtype=float))
    if nodes.ndim != 1 or nodes.size < 2 or not np.all(np.isfinite(nodes)):
        raise ValueError("y_nodes must be a finite 1-D array of at least 2 points")
    if targets.ndim != 1 or not np.all(np.isfinite(targets)):
        raise ValueError("y_targets must be a finite 1-D array")
    n = nodes.size - 1
    lo, hi = nodes[0], nodes[-1]
    expect = lo + (hi - lo) * np.sin(0.5 * np.pi * np.arange(n + 1) / n) ** 2
    if hi == lo or np.abs(nodes - expect).max() > 1e-10 * abs(hi - lo):
        raise ValueError("y_nodes must be Chebyshev-Lobatto points (see lobatto_points)")
    w = lobatto_weights(n)
    diff = targets[:, None] - nodes[None, :]
    exact = diff == 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        q = w / diff
        p = q / q.sum(axis=1, keepdims=True)
    rows = exact.any(axis=1)
    p[rows] = exact[rows].astype(float)
    return p


def first_kind_points(p: int, lo: float, hi: float) -> np.ndarray:
    """The p Chebyshev points of the first kind on [lo, hi]."""
    k = np.arange(p)
    return 0.5 * (lo + hi) + 0.5 * (hi - lo) * np.cos(np.pi * (2 * k + 1) / (2 * p))


def first_kind_weights(p: int) -> np.ndarray:
    """The barycentric weights of :func:`first_kind_points`: (−1)^k sin((2k+1)π/2p) (Berrut & Trefethen 2004)."""
    k = np.arange(p)
    return (-1.0) ** k * np.sin(np.pi * (2 * k + 1) / (2 * p))
