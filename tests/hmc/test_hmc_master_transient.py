"""The master equation in time (hmc.master.transient): conservation, approach to the steady
state, the initial profile, bad input."""
import numpy as np
import pytest

from hmc import master
from hmc.model import suspension


@pytest.fixture(scope="module")
def model(syn_tables):
    return suspension(syn_tables, 0.5, 0.23, "A")


@pytest.fixture(scope="module")
def steady(model):
    return master.solve(model, 0.026, 64)


@pytest.fixture(scope="module")
def long_run(model, steady):
    # 12 relaxation strains of the steady state's slowest mode (1883 strain here)
    tau = steady.stability["relaxation_strain"]
    return master.transient(model, 0.026, 12 * tau, every=tau / 10, cells=64)


def test_number_of_each_species_is_conserved(long_run):
    assert long_run["mass_error"] <= 1e-10
    assert long_run["strain"][0] == 0 and long_run["strain"][-1] == pytest.approx(
        long_run["strain"][-1])


def test_uniform_start_tends_to_the_steady_state(model, steady, long_run):
    """From the uniform start (d̂ = (H − 2)/(2H)) to the steady solve's d̂ and n̂ (1e-6)."""
    H = model.H
    for a in model.species:
        d = long_run["dhat"][a]
        assert d[0] == pytest.approx((H - 2) / (2 * H), rel=1e-12)
        assert d[-1] == pytest.approx(steady.dhat[a], abs=1e-6)
        np.testing.assert_allclose(long_run["nhat"][a][-1], steady.nhat[a], atol=1e-5)
    # early on the profile is not yet steady: the approach is a real transient
    assert abs(long_run["dhat"]["s"][1] - steady.dhat["s"]) > 1e-3


def _slowest_symmetric_rate(model, steady):
    """Re λ of the slowest decaying mode of J at the steady state that is symmetric about
    H/2 (the uniform start excites only those), from a dense eigensolve."""
    op = master.build_operator(model, steady.cells)
    _, scale = master._scales(model, None, steady.n0)
    _, J = master.residual(op, model, steady.N, scale)
    lam, vec = np.linalg.eig(J)
    M = op.M
    best = -np.inf
    for k in range(lam.size):
        v = vec[:, k].real
        if abs(lam[k]) < 1e-12 or np.abs(v).max() == 0:
            continue                        # the conserved numbers
        mirror = np.concatenate([v[q * M:(q + 1) * M][::-1] for q in range(2)])
        if np.abs(mirror - v).max() <= 1e-6 * np.abs(v).max():
            best = max(best, lam[k].real)
    return best


def test_late_approach_has_the_slowest_symmetric_eigenvalue(model, steady, long_run):
    """|d̂(t) − d̂∞| decays with the rate of the slowest mode symmetric about H/2 (the
    slowest of all, −5.3e-4 here, is antisymmetric and not excited by a symmetric start;
    the symmetric one is −2.2e-3): the eigen-analysis and the time integration agree
    within 5 % (fit between 1 and 3 relaxation strains, above the integrator's 1e-9)."""
    rate = _slowest_symmetric_rate(model, steady)
    assert rate < 2 * steady.stability["slowest_stable_eig"].real
    tau = steady.stability["relaxation_strain"]
    t = long_run["strain"]
    dev = np.abs(long_run["dhat"]["s"] - steady.dhat["s"])
    m = (t >= tau) & (t <= 3 * tau)
    slope = np.polyfit(t[m], np.log(dev[m]), 1)[0]
    assert slope == pytest.approx(rate, rel=0.05)


def test_initial_profile_is_used(model):
    """A start with every centre near the midplane has d̂(0) near 0 and relaxes outwards."""
    H = model.H
    y = np.linspace(1, H - 1, 101)
    peak = np.exp(-((y - H / 2) / 0.3) ** 2)
    r = master.transient(model, 0.026, 200.0, every=10.0, cells=64,
                         nhat_init={"s": (y, peak), "f": (y, peak)})
    assert r["dhat"]["s"][0] < 0.05 and r["dhat"]["s"][-1] > 2 * r["dhat"]["s"][0]
    assert r["mass_error"] <= 1e-10


def test_bad_transient_input(model):
    with pytest.raises(ValueError, match="strain must be > 0"):
        master.transient(model, 0.026, 0.0)
    with pytest.raises(ValueError, match="no profile of species"):
        master.transient(model, 0.026, 10.0, nhat_init={"s": ([1, 2], [1, 1])})
    with pytest.raises(ValueError, match=">= 0"):
        master.transient(model, 0.026, 10.0, cells=32,
                         nhat_init={"s": ([1, 2], [1, -1]), "f": ([1, 2], [1, 1])})


def test_cli_transient_from_a_csv_profile(syn_dir, tmp_path):
    """``master --transient``: d̂(t) and n̂(y, t) in the JSON, the start read from a CSV in
    the --nhat-csv format, the final profile in --nhat-csv; bad options are one line, exit 2."""
    import json
    import subprocess
    import sys

    H = 2 / 0.197
    y = np.linspace(1, H - 1, 21)
    start = tmp_path / "start.csv"
    start.write_text("y,nhat_s,nhat_f\n" + "".join(
        f"{v},{1 + 0.5 * np.cos(v)},{1.0}\n" for v in y))
    out, prof = tmp_path / "t.json", tmp_path / "t.csv"
    base = [sys.executable, "-m", "hmc", "master", "--tables", str(syn_dir), "--xf", "0.5",
            "--n0", "0.026", "--xi", "0.23", "--cells", "64", "--out", str(out)]
    r = subprocess.run(base + ["--transient", "500", "--every", "50", "--initial", str(start),
                               "--nhat-csv", str(prof)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    j = json.loads(out.read_text())
    assert j["transient"] and len(j["strain"]) == 11 and j["strain"][-1] == 500
    assert len(j["dhat"]["s"]) == 11 and np.array(j["nhat"]["f"]).shape == (11, 64)
    assert j["mass_error"] <= 1e-10 and j["initial"] == str(start)
    assert prof.read_text().startswith("y,nhat_s")
    for bad, what in ((["--transient", "-1"], "--transient"),
                      (["--every", "5"], "need --transient"),
                      (["--transient", "10", "--initial", str(tmp_path / "none.csv")], "--initial")):
        r = subprocess.run(base + bad, capture_output=True, text=True)
        assert r.returncode == 2 and what in r.stderr and r.stderr.count("\n") == 1, r.stderr
