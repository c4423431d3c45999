"""The master equation keeps n >= 0: the upwind "positive" migration flux.

The central face flux of the former scheme oscillates where the density is peaked
against the migration; on the dense synthetic tables (sharp stiff
sheets and a floppy core) it reaches min n = -1.05e-2 of the peak at 256 cells.
"""

import numpy as np
import pytest

from hmc import master
from hmc import tables as tb
from hmc.model import suspension

from hmc.synthetic import N0_DENSE, XI_DENSE, dense_tables


@pytest.fixture(scope="module")
def dense(tmp_path_factory):
    d = dense_tables(tmp_path_factory.mktemp("dense"))
    return suspension(tb.load_tables(d, 0.197), 0.5, XI_DENSE, "A")


def test_peaked_case_stays_nonnegative(dense):
    # the case is sharp enough for the central flux to go negative ...
    c = master.solve(dense, N0_DENSE, 256, flux="central", stability_check=False)
    assert c.min_density < -1e-3
    # ... and the default flux keeps n >= 0 (up to the solve tolerance; the old default failed this)
    r = master.solve(dense, N0_DENSE, 256)
    assert r.converged and r.residual < 1e-11
    assert r.min_density > -1e-10
    for s in dense.species:
        assert r.nhat[s].min() > -1e-10 * r.nhat[s].max()


def test_face_values_bounded_by_the_cell():
    rng = np.random.default_rng(7)
    for _ in range(20):
        N = rng.exponential(size=64) * (rng.uniform(size=64) < 0.7)  # zeros and spikes
        N[rng.integers(64)] = 1e-300
        s, ds = master.positive_slope(N)
        for face in (N + 0.5 * s, N - 0.5 * s):
            assert np.all(face >= 0) and np.all(face <= 2 * N)
        assert np.all(s[N == 0] == 0)


@pytest.mark.parametrize("floor, power", [(0.0, 1), (1e-3, 4)])
def test_positive_slope_derivatives_and_smooth_limit(floor, power):
    # power 4: densities down to ~1e-8, below the floor (the emptied cells' regime)
    rng = np.random.default_rng(11)
    N = rng.uniform(0.1 ** (1 / power) if floor == 0 else 0.0, 1.0, 40) ** power
    s, ds = master.positive_slope(N, floor)
    eps = 1e-7 if floor == 0 else 1e-8
    for k in (0, 1, 17, 39):  # end cells (one-sided) and interior
        for off in (-1, 0, 1):
            j = k + off
            if not 0 <= j < 40:
                continue
            e = np.zeros(40)
            e[j] = eps
            fd = (master.positive_slope(N + e, floor)[0][k] - master.positive_slope(N - e, floor)[0][k]) / (2 * eps)
            assert ds[k, off + 1] == pytest.approx(fd, rel=1e-6 if floor == 0 else 1e-5, abs=1e-9 if floor == 0 else 1e-8)
    # a resolved profile: the slope is Fromm's centred one to O(c^3/N^2)
    y = np.linspace(0, 1, 200)
    N = 1 + 0.5 * np.sin(3 * y)
    s, _ = master.positive_slope(N)
    c = 0.5 * (N[2:] - N[:-2])
    assert np.abs(s[1:-1] - c).max() < np.abs(c).max() ** 3 / (8 * N.min() ** 2) * 1.01


def test_empty_cell_does_not_lose_mass(dense):
    # semi-discrete positivity: a cell with N_k = 0 has dN_k/dt >= 0, whatever the others
    op = master.build_operator(dense, 64)
    _, scale = master._scales(dense, None, N0_DENSE)
    rng = np.random.default_rng(5)
    hits = 0
    for _ in range(10):
        N = rng.exponential(size=128) * 0.02
        empty = rng.uniform(size=128) < 0.3
        N[empty] = 0.0
        F, _ = master.residual(op, dense, N, scale, with_jacobian=False)
        assert np.all(F[empty] >= -1e-15 * np.abs(F).max())
        opc = master.build_operator(dense, 64, "central")
        Fc, _ = master.residual(opc, dense, N, scale, with_jacobian=False)
        hits += np.sum(Fc[empty] < -1e-12 * np.abs(Fc).max())
    assert hits > 0  # the central flux drains empty cells


def test_flux_choice_within_grid_error(syn_tables):
    # both fluxes are second order and converge to the same limit: at 256 cells they differ by
    # less than the Richardson grid-error estimate
    m = suspension(syn_tables, 0.5, 0.23, "A")
    r = master.solve(m, 0.026, 256)
    master.grid_error(r)
    c = master.solve(m, 0.026, 256, flux="central")
    for s in m.species:
        assert abs(r.dhat[s] - c.dhat[s]) < r.grid["dhat_grid_err"][s]
