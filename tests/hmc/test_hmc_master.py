"""Master-equation solver: conservation, Jacobian, steady state, grid convergence."""

import numpy as np
import pytest

from hmc import master
from hmc import tables as tb

H = 2 / 0.197


@pytest.fixture(scope="module")
def model(syn_tables):
    return tb.suspension(syn_tables, 0.5, 0.23, "A")


def test_conservative_and_exact_jacobian(model):
    op = master.build_operator(model, 40)
    tot, scale = master._scales(model, None, 0.026)
    rng = np.random.default_rng(0)
    N = rng.uniform(0.5, 1.5, 80) * 0.01
    F, J = master.residual(op, model, N, scale)
    M = op.M
    for q in range(2):  # number of each species is conserved exactly
        assert abs(F[q * M:(q + 1) * M].sum()) < 1e-15 * np.abs(F).sum() + 1e-20
    np.testing.assert_allclose(J.sum(axis=0), 0, atol=1e-14 * np.abs(J).max())
    eps = 1e-7
    Jfd = np.empty_like(J)
    for c in range(N.size):
        e = np.zeros_like(N)
        e[c] = eps
        Jfd[:, c] = (master.residual(op, model, N + e, scale, False)[0]
                     - master.residual(op, model, N - e, scale, False)[0]) / (2 * eps)
    np.testing.assert_allclose(J, Jfd, rtol=1e-6, atol=1e-9 * np.abs(J).max())


def test_offset_quadrature_rates():
    for h in (0.1, 0.0317):
        m, s, w = master.offset_nodes(h, 2.5)
        # uniform partner density: rate per particle n int |s| ds = n delta_cut^2
        assert (w * h).sum() == pytest.approx(2.5**2, rel=1e-12)
        assert np.all(np.abs(s) <= 2.5)


def test_steady_state_properties(model):
    r = master.solve(model, 0.026, 128)
    assert r.converged and r.residual < 1e-11
    for s in model.species:
        assert r.nhat[s].mean() == pytest.approx(1.0)
        np.testing.assert_allclose(r.nhat[s], r.nhat[s][::-1], atol=1e-8)  # symmetric model
        assert 0 < r.dhat[s] < 1
    assert r.dhat["s"] > r.dhat["f"]  # floppy migrates more: nearer the centre
    assert r.min_density > -1e-3
    b = r.binned(32)
    assert b["s"].mean() == pytest.approx(1.0)


def test_grid_convergence_second_order(model):
    g = master.grid_convergence(model, 0.026, cells=(64, 128, 256))
    for s in model.species:
        assert g["order"][s] > 1.5
        d = g["dhat"][s]
        assert abs(d[2] - d[1]) < 0.3 * abs(d[1] - d[0])


def test_cases_and_pure(syn_tables):
    for case in "BC":
        r = master.solve(tb.suspension(syn_tables, 0.5, 0.23, case), 0.026, 64)
        assert r.converged
    r = master.solve(tb.suspension(syn_tables, 0.0, 0.23, "A"), 0.026, 64)
    assert r.model.species == ("s",)


def test_bad_input(model):
    with pytest.raises(ValueError):
        master.solve(model, 0.0)
    with pytest.raises(ValueError):
        master.solve(model, 0.026, cells=4)
