"""The master equation where the migration empties cells: the stability of its steady state.

On the fast preset's tables (``data/fast_preset_tables``) the floppy and stiff species leave
the cells next to the walls empty; the march leaves round-off there, of either sign.  The
positive flux's slope, 2 c N / sqrt(4 N^2 + c^2), is a ratio of two round-off numbers there,
and so is its Jacobian: it reported positive eigenvalues that the dynamics do not have, and
the phi_v 0.04 calibration died on one trial point.  The flux's density floor makes the
Jacobian there that of first-order upwinding (stable); ``confirm_instability`` tests what
the eigen-analysis still claims against the dynamics.
"""

from pathlib import Path

import numpy as np
import pytest

from hmc import calibrate as cal
from hmc import master
from hmc import tables as tb
from hmc.model import suspension

FAST_TABLES = Path(__file__).parent / "data" / "fast_preset_tables"
#: trial points of the phi_v 0.04 calibration (X_f 0.5) on these tables that stopped the
#: workflow: the one found on a fresh clone elsewhere, and the one this machine's
#: calibration reached (its fit_xi scan: xi at the bound, n0 from fit_n0)
FAILED_POINTS = [(0.06180339887498948, 0.02272223922403802), (9.64487567844974e-07, 0.021421821897724284)]


@pytest.fixture(scope="module")
def fast_tables():
    return tb.load_tables(FAST_TABLES, 0.197, species=("s", "f"))


def test_slope_in_an_emptied_region_is_first_order_upwind():
    rng = np.random.default_rng(3)
    M = 64
    N = np.concatenate([rng.uniform(0.5, 1.0, 40), 1e-20 * rng.standard_normal(M - 40)])  # round-off, +-
    floor = master.DENSITY_FLOOR * N.sum() / M
    s, ds = master.positive_slope(N, floor)
    empty = slice(42, M)  # cells whose whole stencil is round-off
    # the slope and its Jacobian vanish there (the flux is N_k: first-order upwind) ...
    assert np.abs(s[empty]).max() < 1e-30
    assert np.abs(ds[empty]).max() < 1e-10
    # ... while without the floor the Jacobian there is a ratio of round-off, of order 1
    _, ds0 = master.positive_slope(N, 0.0)
    assert np.abs(ds0[empty]).max() > 0.1
    # where the density is resolved the floor changes nothing measurable
    s0, _ = master.positive_slope(N, 0.0)
    np.testing.assert_allclose(s[1:39], s0[1:39], rtol=1e-14, atol=0)
    # positivity: both face values stay in [0, 2 N] for N >= 0
    Np = np.abs(N)
    sp, _ = master.positive_slope(Np, floor)
    for face in (Np + 0.5 * sp, Np - 0.5 * sp):
        assert np.all(face >= 0) and np.all(face <= 2 * Np)


@pytest.mark.parametrize("xi, n0", FAILED_POINTS)
def test_failed_calibration_points_are_stable(fast_tables, xi, n0):
    model = suspension(fast_tables, 0.5, xi, "A")
    r = master.solve(model, n0, 512)
    st = r.stability
    # stable by the Jacobian itself, with no claim left for the dynamics to reject
    assert st["stable"] and st["max_eig"] < -1e-4 and "unconfirmed_max_eig" not in st
    assert not r.symmetry_broken and master.asymmetry(r.N, 512, 2) < 1e-9
    # the emptied cells are there (the case this guards)
    for q in range(2):
        Nq = r.N[q * 512:(q + 1) * 512]
        assert np.sum(Nq < 1e-12 * Nq.max()) > 20
    # the calibration's model call returns what the solve gives
    assert cal.model_dhat(fast_tables, 0.5, xi, n0, 512) == pytest.approx(r.dhat, rel=1e-12)


def _scan(tables, xis, n0s):
    out = np.empty((len(n0s), len(xis), 2))
    for i, n0 in enumerate(n0s):
        for j, xi in enumerate(xis):
            r = master.solve(suspension(tables, 0.5, xi, "A"), n0, 512)
            assert r.stability["stable"] and "unconfirmed_max_eig" not in r.stability, (xi, n0)
            assert not r.symmetry_broken, (xi, n0)
            out[i, j] = r.dhat["s"], r.dhat["f"]
    return out


def _check_smooth(d, xis):
    # one branch over the whole range: d-hat_f falls with xi, without jumps (at xi steps of 0.2
    # the steps measure 0.0067-0.0109 and their changes <= 0.001; a jump to the symmetry-broken
    # branch, >= 0.004 in d-hat_f, would exceed a quarter of the smallest step)
    df = d[:, :, 1]
    step = np.diff(df, axis=1)
    assert np.all(step < 0)
    assert np.abs(np.diff(step, axis=1)).max() < 0.25 * np.abs(step).min() * (xis[1] - xis[0]) / 0.2


def test_phi04_calibration_range_has_no_failed_solve(fast_tables):
    xis, n0s = np.linspace(0.0, 1.0, 6), np.linspace(0.018, 0.03, 4)
    _check_smooth(_scan(fast_tables, xis, n0s), xis)


@pytest.mark.slow
def test_phi04_calibration_range_has_no_failed_solve_fine_scan(fast_tables):
    # ~1 min: 11 x 7 solves at 512 cells
    xis, n0s = np.linspace(0.0, 1.0, 11), np.linspace(0.018, 0.03, 7)
    _check_smooth(_scan(fast_tables, xis, n0s), xis)


def test_failed_solve_in_a_fit_is_one_line_naming_the_point(fast_tables, monkeypatch):
    real = master.solve
    calls = []

    def fails_third(*a, **k):
        calls.append(a)
        if len(calls) == 3:
            raise master.NotConverged("master equation not converged after 400 steps (residual 1e-3)")
        return real(*a, **k)

    monkeypatch.setattr(master, "solve", fails_third)
    with pytest.raises(cal.CalibrationError) as e:
        cal.fit_xi(fast_tables, 0.0221, 0.5, {"s": 0.28, "f": 0.2}, {"s": 0.01, "f": 0.01}, cells=64)
    msg = str(e.value)
    assert "\n" not in msg
    assert "X_f 0.5" in msg and "xi 0.2" in msg and "n0 0.0221" in msg and "64 cells" in msg
    assert "not converged after 400 steps" in msg
