"""Master-equation solver: conservation, Jacobian, steady state, grid convergence.

Stability and symmetry breaking: test_hmc_master_stability.py; positivity and the
migration flux: test_hmc_master_positivity.py; the CLI: test_hmc_master_cli.py.
"""

import numpy as np
import pytest

from hmc import master
from hmc import synthetic as syn
from hmc import tables as tb
from hmc.model import suspension

H = 2 / 0.197


@pytest.fixture(scope="module")
def model(syn_tables):
    return suspension(syn_tables, 0.5, 0.23, "A")


@pytest.mark.parametrize("flux", master.FLUXES)
def test_conservative_and_exact_jacobian(model, flux):
    op = master.build_operator(model, 40, flux)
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
    """Measured at 128 cells: d-hat_s 0.491141, d-hat_f 0.242208 (256 cells: 0.493172, 0.240887;
    512: 0.493718, 0.240555, second order).  The tolerance 1e-4 is a twentieth of the 128-to-256
    change, so a change of the scheme as large as its own discretisation error fails it; the
    solve is deterministic to its residual (~1e-11)."""
    r = master.solve(model, 0.026, 128)
    assert r.residual < 1e-11
    assert r.dhat["s"] == pytest.approx(0.491141, abs=1e-4)
    assert r.dhat["f"] == pytest.approx(0.242208, abs=1e-4)
    for s in model.species:
        # n0^a is the mean over the whole slit: mean H/(H - 2a) over the cells of [a, H - a]
        assert r.nhat[s].mean() == pytest.approx(H / (H - 2))
        np.testing.assert_allclose(r.nhat[s], r.nhat[s][::-1], atol=1e-8)  # symmetric model
    assert r.dhat["s"] > r.dhat["f"]  # floppy migrates more: nearer the centre
    assert r.min_density > -1e-10  # n >= 0 up to the solve tolerance
    assert r.stability["stable"] and not r.symmetry_broken
    b = r.binned(32)
    assert b["s"].mean() == pytest.approx(H / (H - 2))


@pytest.mark.parametrize("cells,bins", [(64, 16), (60, 16)])  # bins dividing the cells and not
def test_uniform_accessible_density_gives_slit_factor(tmp_path, cells, bins):
    # no migration and no collisions: the uniform start is the steady state; a uniform
    # density over [a, H - a] is n = N/(H - 2a) = n0 H/(H - 2a)
    d = syn.synthetic_tables(tmp_path, amp=(0.0, 0.0), coef={p: 0.0 for p in tb.PAIRS})
    m = suspension(tb.load_tables(d, 0.197), 0.5, 0.23, "A")
    r = master.solve(m, 0.026, cells)
    assert r.steps == 0 and r.residual < 1e-14  # Delta = 0: only rounding in the cloud-in-cell deposit
    want = H / (H - 2)
    assert want == pytest.approx(1.2453, abs=1e-4)
    js = r.to_dict(n_bins=bins)
    for s in m.species:
        np.testing.assert_allclose(r.nhat[s], want, rtol=1e-13)
        np.testing.assert_allclose(r.binned(bins)[s], want, rtol=1e-13)
        np.testing.assert_allclose(js["nhat_binned"][s], want, rtol=1e-13)
    assert js["nhat_normalisation"].startswith("n/(X_a n0)")


def test_grid_convergence_second_order(model):
    g = master.grid_convergence(model, 0.026, cells=(64, 128, 256))
    for s in model.species:
        assert g["order"][s] > 1.5
        d = g["dhat"][s]
        assert abs(d[2] - d[1]) < 0.3 * abs(d[1] - d[0])


def test_cases_and_pure(syn_tables):
    """The control cases change the model and so the steady state: B (one mean migration: the
    heterogeneous collisions alone) and C (one mean collision table: the migration alone) each
    segregate the species the same way as A, and less (on these tables d_s - d_f is 0.236 in A,
    0.167 in B and 0.098 in C); each solve ends below its residual tolerance (a solve that does
    not is NotConverged, not a result)."""
    seg = {}
    for case in "ABC":
        r = master.solve(suspension(syn_tables, 0.5, 0.23, case), 0.026, 64)
        assert r.residual < 1e-11
        seg[case] = r.dhat["s"] - r.dhat["f"]
    assert seg["A"] - seg["B"] > 0.03 and seg["B"] - seg["C"] > 0.03 and seg["C"] > 0.05
    with pytest.raises(master.NotConverged):
        master.solve(suspension(syn_tables, 0.5, 0.23, "A"), 0.026, 64, max_steps=1)
    r = master.solve(suspension(syn_tables, 0.0, 0.23, "A"), 0.026, 64)
    assert r.model.species == ("s",)


def test_bad_input(model):
    with pytest.raises(ValueError):
        master.solve(model, 0.0)
    with pytest.raises(ValueError):
        master.solve(model, 0.026, cells=4)
