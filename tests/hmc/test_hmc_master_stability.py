"""Stability of the master equation's steady state and the march to the stable one.

Dense synthetic tables (hmc.synthetic.dense_tables): v_w = U/y^2 per wall (U_s = 0.156, U_f = 0.212,
superposed in the slit, i.e. :func:`hmc.synthetic.dense_tables`, with these
amplitudes) and Delta^{ab}(delta) = A_ab delta exp(-delta/0.7) (A_ss 0.50, A_ff
0.40, A_sf 0.62, A_fs 0.28); X_f = 0.5, case A.  At n0 = 0.093, xi = 0.63 the
symmetric root is unstable (issue: lambda ~ +3e-7 per strain at 1024-4096 cells
with the central flux, stable mirror-image pair at d-hat ~ (0.4884, 0.1024), HMC
0.4895 / 0.1038 over 3.5e7 strain); at the paper's phi_v = 0.04 parameters
(n0 = 0.026, xi = 0.23) it is stable (issue: slowest eigenvalue ~ -8e-5).
"""

from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla

from hmc import master
from hmc import tables as tb
from hmc.model import suspension
from hmc.synthetic import N0_DENSE, XI_DENSE, dense_tables

H = 2 / 0.197
N0_PHI04, XI_PHI04 = 0.026, 0.23
STABLE_DHAT_F = 0.1024  # the stable state at 1024-4096 cells (independent solver)


@pytest.fixture(scope="module")
def dense_dir(tmp_path_factory):
    return dense_tables(tmp_path_factory.mktemp("dense"))


@pytest.fixture(scope="module")
def dense(dense_dir):
    return suspension(tb.load_tables(dense_dir, 0.197), 0.5, XI_DENSE, "A")


@pytest.fixture(scope="module")
def symmetric512(dense):
    return master.solve(dense, N0_DENSE, 512, follow_unstable=False)


@pytest.fixture(scope="module")
def stable512(dense):
    return master.solve(dense, N0_DENSE, 512)


def _jacobian(r):
    op = master.build_operator(r.model, r.cells, r.flux)
    _, scale = master._scales(r.model, r.n_particles, r.n0)
    return op, scale, master.residual(op, r.model, r.N, scale)


def test_reduced_jacobian_is_the_restriction(syn_tables):
    # J restricted to the zero-sum subspace has J's spectrum without the one mass zero per species
    m = suspension(syn_tables, 0.5, 0.23, "A")
    r = master.solve(m, 0.026, 64, stability_check=False)
    op, scale, (F, J) = _jacobian(r)
    lam_full = np.sort_complex(sla.eigvals(J))
    R = master.reduced_jacobian(J, 64, 2)
    lam_red = sla.eigvals(R)
    scale_j = np.abs(lam_full).max()
    zeros = np.abs(lam_full) < 1e-12 * scale_j
    assert zeros.sum() == 2  # one per species
    assert np.abs(lam_red).min() > 1e-9 * scale_j  # the mass zeros are gone
    np.testing.assert_allclose(np.sort_complex(lam_red), np.sort_complex(lam_full[~zeros]), rtol=1e-7,
                               atol=1e-10 * scale_j)
    # the lifted vector is zero-sum per species and R acts as J on it
    x = np.random.default_rng(3).normal(size=R.shape[0])
    v = master.lift(x, 64, 2)
    assert abs(v[:64].sum()) < 1e-12 and abs(v[64:].sum()) < 1e-12
    np.testing.assert_allclose(master.lift(R @ x, 64, 2), J @ v, atol=1e-12 * np.abs(J).max())


def test_symmetric_root_of_dense_case_is_unstable(symmetric512, dense):
    r = symmetric512
    st = r.stability
    assert r.converged and r.residual < 1e-11 and not r.symmetry_broken
    # the uniform start keeps the symmetry, up to rounding amplified along the unstable
    # mode (measured 6e-7; the stable state below: 1.7)
    assert master.asymmetry(r.N, 512, 2) < 1e-5
    # issue: one positive eigenvalue ~ +3e-7 per strain
    assert not st["stable"] and 1e-7 < st["max_eig"] < 1e-6
    assert st["eigenvalues"].real[1] < 0 and abs(st["eigenvalues"][0].imag) == 0  # one real unstable mode
    # the mode is antisymmetric (it shifts the layers sideways), to the state's own symmetry
    mode = st["unstable_mode"]
    for q in range(2):
        v = mode[q * 512:(q + 1) * 512]
        np.testing.assert_allclose(v, -v[::-1], atol=1e-5 * np.abs(mode).max())


def _dense_max_eig(r):
    _, _, (F, J) = _jacobian(r)
    return sla.eigvals(master.reduced_jacobian(J, r.cells, len(r.model.species)))


def test_sparse_stability_matches_dense_eigensolve(dense):
    # 256 cells: the symmetric state is stable there, its slowest modes a complex pair
    r = master.solve(dense, N0_DENSE, 256, follow_unstable=False)
    lam = _dense_max_eig(r)
    top = lam[np.argmax(lam.real)]
    assert abs(top.imag) > 0 and r.stability["stable"]
    assert r.stability["max_eig"] == pytest.approx(top.real, rel=1e-6)
    got = np.sort(r.stability["eigenvalues"].real)[::-1]
    np.testing.assert_allclose(got[:4], np.sort(lam.real)[::-1][:4], rtol=1e-6)


@pytest.mark.slow
def test_sparse_stability_matches_dense_eigensolve_unstable(symmetric512):
    # ~15-30 s: the dense eigensolve of the 1022 x 1022 reduced Jacobian
    lam = _dense_max_eig(symmetric512)
    assert np.sum(lam.real > master.ZERO_EIG) == 1
    assert symmetric512.stability["max_eig"] == pytest.approx(lam.real.max(), rel=1e-6)


def test_march_to_the_stable_state(stable512, symmetric512, dense):
    r = stable512
    assert r.symmetry_broken and r.stability["stable"]
    assert r.stability["max_eig"] <= master.ZERO_EIG and np.all(r.stability["eigenvalues"].real <= master.ZERO_EIG)
    # the symmetric root it started from is reported beside it
    assert r.symmetric["dhat"] == pytest.approx(symmetric512.dhat, abs=1e-12)
    assert r.symmetric["stability"]["max_eig"] == pytest.approx(symmetric512.stability["max_eig"], rel=1e-9)
    # a root (converged), conserving each species, and clearly asymmetric
    assert r.residual < 1e-11
    for q in range(2):
        assert r.N[q * 512:(q + 1) * 512].sum() == pytest.approx(symmetric512.N[q * 512:(q + 1) * 512].sum(),
                                                                 rel=1e-12)
    assert master.asymmetry(r.N, 512, 2) > 0.1
    assert np.abs(r.nhat["f"] - r.nhat["f"][::-1]).max() > 1.0  # n-hat reported unsymmetrised
    # d-hat: the floppy core off the centreline; the stable value, not the symmetric one
    assert r.dhat["f"] - r.symmetric["dhat"]["f"] > 0.004
    assert abs(r.dhat["f"] - STABLE_DHAT_F) < 2e-3
    assert abs(r.dhat["s"] - r.symmetric["dhat"]["s"]) < 1e-3
    # the sign convention: the suspension's centroid moved to +y
    y = r.y - H / 2
    assert sum((y * r.N[q * 512:(q + 1) * 512]).sum() for q in range(2)) > 0
    # its mirror image is the twin stable root
    op, scale, _ = _jacobian(r)
    mirror = np.concatenate([r.N[q * 512:(q + 1) * 512][::-1] for q in range(2)])
    Fm, _ = master.residual(op, dense, mirror, scale, with_jacobian=False)
    assert np.abs(Fm).sum() / mirror.sum() < 1e-10
    # JSON: both states, stated
    js = r.to_dict()
    assert js["symmetry_broken"] is True and js["nhat_symmetrized"] is False
    assert js["symmetric"]["max_eig"] > 0 and not js["symmetric"]["stable"]
    assert js["stable"]["stable"] and js["stable"]["dhat"] == js["dhat"]
    assert js["symmetric"]["escape_strain"] == pytest.approx(1 / js["symmetric"]["max_eig"])


@pytest.mark.slow
def test_dense_case_grid_independent(dense, stable512):
    # ~25 s: 1024 cells (dense 2048 x 2048 solves)
    r = master.solve(dense, N0_DENSE, 1024)
    assert r.symmetry_broken and r.stability["stable"]
    lam512, lam1024 = stable512.symmetric["stability"]["max_eig"], r.symmetric["stability"]["max_eig"]
    assert 1e-7 < lam1024 < 1e-6
    assert abs(lam1024 / lam512 - 1) < 0.2  # measured 3.19e-7, 3.10e-7
    assert abs(r.dhat["f"] - stable512.dhat["f"]) < 1e-3 and abs(r.dhat["s"] - stable512.dhat["s"]) < 1e-3
    assert abs(r.dhat["f"] - STABLE_DHAT_F) < 1e-3


def test_phi04_symmetric_state_is_stable(dense_dir, syn_tables):
    m = suspension(tb.load_tables(dense_dir, 0.197), 0.5, XI_PHI04, "A")
    r = master.solve(m, N0_PHI04, 256)
    st = r.stability
    assert st["stable"] and not r.symmetry_broken
    assert master.asymmetry(r.N, 256, 2) < 1e-9
    assert -1e-3 < st["max_eig"] < -1e-5  # issue: ~ -8e-5
    assert st["slowest_stable_eig"] == st["max_eig"]
    assert st["relaxation_strain"] == pytest.approx(1 / abs(st["max_eig"]))
    js = r.to_dict()
    assert js["advised_strain"] == pytest.approx(master.STRAIN_PER_TAU * st["relaxation_strain"])
    assert js["stability"]["escape_strain"] is None
    # conftest tables (the agreement tests' model): the HMC's tau_int measured there,
    # 650-3600 strain over 16 replicas (tests/hmc/test_hmc_agreement.py), is below 2 tau
    r = master.solve(suspension(syn_tables, 0.5, XI_PHI04, "A"), N0_PHI04, 256)
    assert r.stability["stable"]
    assert 2 * r.stability["relaxation_strain"] > 3600


def _fake_unstable_first(monkeypatch, calls):
    """master.stability that reports the first state it sees as unstable along an antisymmetric mode."""
    real = master.stability

    def first_one_unstable(J, M, ns, k=6):
        st = real(J, M, ns, k)
        calls.append(st)
        if len(calls) == 1:
            mode = np.concatenate([np.linspace(-1.0, 1.0, M) for _ in range(ns)])
            st = dict(st, max_eig=0.05, stable=False, unstable_mode=mode)
        return st

    monkeypatch.setattr(master, "stability", first_one_unstable)


def test_instability_the_dynamics_do_not_show_returns_the_symmetric_state(syn_tables, monkeypatch):
    """A positive eigenvalue that the dynamics do not confirm (:func:`hmc.master.confirm_instability`)
    does not change what is returned: the symmetric state, stable, with the claim and the check
    beside it.  Here the claim is planted on a stable state: the perturbation along the claimed
    mode decays in time."""
    model = suspension(syn_tables, 0.0, 0.23, "A")
    calls = []
    _fake_unstable_first(monkeypatch, calls)
    r = master.solve(model, 0.026, 128)
    assert len(calls) == 1  # no march along the mode
    assert not r.symmetry_broken and r.stability["stable"]
    assert r.stability["unconfirmed_max_eig"] == 0.05
    check = r.stability["confirmation"]
    assert not check["confirmed"] and check["claimed"] == 0.05
    assert check["measured"] < 0 and check["growth"] < 1
    assert master.asymmetry(r.N, 128, 1) <= master.ASYMMETRIC
    js = master._stability_json(r.stability)
    assert js["unconfirmed_max_eig"] == 0.05 and js["confirmation"]["confirmed"] is False


def test_march_that_comes_back_to_the_symmetric_state_does_not_break_it(syn_tables, monkeypatch):
    """A claim that the check passes but the march along the mode does not bear out (it returns
    to the symmetric state) is reported as unconfirmed, the symmetric state returned."""
    model = suspension(syn_tables, 0.0, 0.23, "A")
    calls = []
    _fake_unstable_first(monkeypatch, calls)
    monkeypatch.setattr(master, "confirm_instability",
                        lambda *a, **k: dict(claimed=0.05, measured=0.05, strain=40.0, growth=16.0, confirmed=True))
    r = master.solve(model, 0.026, 128)
    assert len(calls) == 2
    assert not r.symmetry_broken and r.stability["stable"]
    assert r.stability["unconfirmed_max_eig"] == 0.05
    assert master.asymmetry(r.N, 128, 1) <= master.ASYMMETRIC


def test_genuine_instability_is_confirmed_by_the_dynamics(stable512):
    """The dense case's symmetric root: the implicit-Euler runs along its mode grow at the
    eigenvalue's rate (measured 3.1905e-7 against 3.1911e-7 per strain at 512 cells), so the
    march to the broken state goes ahead."""
    check = stable512.symmetric["stability"]["confirmation"]
    assert check["confirmed"]
    assert check["measured"] == pytest.approx(check["claimed"], rel=0.01)
    assert check["growth"] == pytest.approx(16.0, rel=0.02)  # 2 per step over 4 steps of 1/(2 lambda)
    assert check["claimed"] == stable512.symmetric["stability"]["max_eig"]


def test_stability_does_not_depend_on_earlier_eigensolves(dense):
    """The same Jacobian gives the same spectrum whatever ARPACK ran before in the process
    (it used to draw its start vector from a process-wide random state: the full test run
    then sent the dense case's march to another unstable state)."""
    from scipy.sparse.linalg import eigs

    r = master.solve(dense, N0_DENSE, 128, follow_unstable=False)
    _, _, (F, J) = _jacobian(r)
    first = master.stability(J, r.cells, 2)
    rng = np.random.default_rng(7)
    for _ in range(3):  # advance ARPACK's own random state
        eigs(rng.standard_normal((40, 40)), k=3)
    again = master.stability(J, r.cells, 2)
    assert np.array_equal(first["eigenvalues"], again["eigenvalues"])
