"""Chebyshev tools of the slit: Gauss–Lobatto points, differentiation, Clenshaw–Curtis and
barycentric interpolation exact to their degree and not beyond; bad input refused."""
import numpy as np
import pytest

from bie.slit.chebyshev import (check_degree, check_length, clenshaw_curtis_weights, first_kind_points,
                                first_kind_weights, lobatto_diff, lobatto_interpolation, lobatto_points)


def _rel(a, b):
    return np.abs(a - b).max() / np.abs(b).max()


@pytest.mark.parametrize("ny", [8, 17, 32, 64])
def test_lobatto_diff_exact_on_polynomials(ny):
    h = 2.5
    y = lobatto_points(ny, h)
    assert y[0] == 0.0 and y[-1] == h and np.all(np.diff(y) > 0)
    assert np.abs(y + y[::-1] - h).max() <= 1e-15 * h
    p = np.polynomial.Polynomial(np.random.default_rng(ny).normal(size=ny + 1))
    t = 2.0 * y / h - 1.0                       # degree-ny polynomial of y, O(1) values
    exact = 2.0 / h * p.deriv()(t)
    assert _rel(lobatto_diff(ny, h) @ p(t), exact) <= 1e-10


def test_lobatto_diff_not_exact_beyond_degree():
    # the test above can fail: degree ny + 1 is not differentiated exactly
    ny, h = 8, 1.0
    y = lobatto_points(ny, h)
    assert _rel(lobatto_diff(ny, h) @ y ** (ny + 1), (ny + 1) * y ** ny) > 1e-6


def test_barycentric_spectral_and_exact_at_nodes():
    h = 3.0
    y = lobatto_points(32, h)
    assert np.array_equal(lobatto_interpolation(y, y), np.eye(33))
    t = np.random.default_rng(0).uniform(0.0, h, 200)
    err = [_rel(lobatto_interpolation(lobatto_points(n, h), t) @ np.sin(2 * lobatto_points(n, h) + 0.3),
                np.sin(2 * t + 0.3)) for n in (8, 16, 32)]
    assert err[0] > 1e-6 and err[1] < 1e-2 * err[0] and err[2] <= 1e-13
    with pytest.raises(ValueError, match="Chebyshev-Lobatto"):
        lobatto_interpolation(np.linspace(0.0, h, 33), t)


def test_clenshaw_curtis_exact_on_polynomials():
    for ny in (8, 9, 32):
        y = lobatto_points(ny, 2.0)
        w = clenshaw_curtis_weights(ny, 2.0)
        assert abs(w @ y ** ny - 2.0 ** (ny + 1) / (ny + 1)) <= 1e-13 * 2.0 ** (ny + 1)


def test_first_kind_points_are_the_roots_and_weights_interpolate():
    p, lo, hi = 6, -1.3, 2.1
    x = first_kind_points(p, lo, hi)
    t = (2.0 * x - lo - hi) / (hi - lo)
    assert np.abs(np.polynomial.chebyshev.chebval(t, [0] * p + [1])).max() <= 1e-13
    # the barycentric formula with these weights interpolates a degree p − 1 polynomial exactly
    f = np.polynomial.Polynomial(np.arange(1.0, p + 1))
    s = np.linspace(lo, hi, 37)[1:-1]
    q = first_kind_weights(p) / (s[:, None] - x[None, :])
    got = (q @ f(x)) / q.sum(axis=1)
    assert _rel(got, f(s)) <= 1e-12


@pytest.mark.parametrize("bad", [0, -3, 2.5, True, "8"])
def test_a_bad_degree_is_refused(bad):
    with pytest.raises(ValueError, match="positive integer"):
        check_degree(bad)


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf"), True])
def test_a_bad_length_is_refused_by_name(bad):
    with pytest.raises(ValueError, match="^H must be"):
        check_length("H", bad)
    with pytest.raises(ValueError, match="H must be"):
        lobatto_points(8, bad)
