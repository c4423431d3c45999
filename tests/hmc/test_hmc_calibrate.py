"""hmc.calibrate: the paper's calibration of n0 and xi, as a synthetic round trip."""
import json
import subprocess
import sys

import pytest

from hmc import calibrate as cal

N0, XI, XF, ERR, CELLS = 0.026, 0.23, 0.5, 0.005, 64


@pytest.fixture(scope="module")
def truth(syn_tables):
    """d-hat that the master equation itself gives at the known (n0, xi)."""
    pure = cal._dhat(syn_tables, 0.0, 1.0, N0, CELLS)["s"]
    mix = cal._dhat(syn_tables, XF, XI, N0, CELLS)
    return pure, mix


@pytest.fixture(scope="module")
def fit(syn_tables, truth):
    pure, mix = truth
    return cal.calibrate(syn_tables, (pure, ERR), (XF, mix["s"], ERR, mix["f"], ERR), cells=CELLS)


def test_round_trip_recovers_n0_and_xi(fit):
    """Exact model data: both parameters back to far below their stated errors."""
    n, x = fit["n0"], fit["xi"]
    assert abs(n["n0"] - N0) <= 1e-3 * n["n0_err"]
    assert abs(x["xi"] - XI) <= 1e-3 * x["xi_err"]
    assert x["chi2"] < 1e-8 and not x["on_bound"]
    assert 0 < n["n0_err"] < N0 and 0 < x["xi_err_fit"] <= x["xi_err"] < 1


def test_stated_errors_are_the_response_to_the_data_errors(syn_tables, truth, fit):
    """Moving the pure d-hat by its error moves n0 by n0_err (10 %); moving each mixture d-hat
    by its error moves xi by amounts whose quadrature sum is xi_err_fit (15 %): the errors
    are what linear propagation through the model says."""
    pure, mix = truth
    n_up = cal.fit_n0(syn_tables, pure + ERR, ERR, cells=CELLS)
    assert abs(n_up["n0"] - N0) == pytest.approx(fit["n0"]["n0_err"], rel=0.10)
    shifts = []
    for a in ("s", "f"):
        d = dict(mix)
        d[a] += ERR
        shifts.append(cal.fit_xi(syn_tables, N0, XF, d, {"s": ERR, "f": ERR}, cells=CELLS)["xi"]
                      - XI)
    assert (shifts[0] ** 2 + shifts[1] ** 2) ** 0.5 == pytest.approx(fit["xi"]["xi_err_fit"],
                                                                     rel=0.15)


def test_unreachable_or_bad_data_is_refused(syn_tables):
    with pytest.raises(ValueError, match="must be in"):
        cal.fit_n0(syn_tables, 1.5, ERR, cells=CELLS)
    with pytest.raises(ValueError, match="error must be > 0"):
        cal.fit_n0(syn_tables, 0.4, 0.0, cells=CELLS)
    with pytest.raises(ValueError, match="mixture"):
        cal.fit_xi(syn_tables, N0, 0.0, {"s": 0.4, "f": 0.3}, {"s": ERR, "f": ERR}, cells=CELLS)


def test_cli(syn_dir, truth, tmp_path):
    pure, mix = truth
    out = tmp_path / "c.json"
    base = [sys.executable, "-m", "hmc", "calibrate", "--tables", str(syn_dir), "--cells",
            str(CELLS), "--out", str(out)]
    r = subprocess.run(base + ["--pure", str(pure), str(ERR), "--mixture", str(XF),
                               str(mix["s"]), str(ERR), str(mix["f"]), str(ERR)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    j = json.loads(out.read_text())
    assert j["n0"]["n0"] == pytest.approx(N0, rel=1e-6) and j["xi"]["xi"] == pytest.approx(XI, abs=1e-5)
    assert set(j["tables_read"]) >= {"migration_s.csv", "collision_sf.csv"}
    r = subprocess.run(base + ["--pure", "0.4", "-1", "--mixture", "0.5", "0.4", "0.01", "0.3",
                               "0.01"], capture_output=True, text=True)
    assert r.returncode == 2 and "--pure" in r.stderr and r.stderr.count("\n") == 1


def test_model_commands_take_a_calibration(syn_dir, fit, tmp_path):
    """`hmc master --calibration FILE` uses the fitted n0 and xi (and says so); with --n0 too,
    or without either, it is a one-line error."""
    calib = tmp_path / "calibration.json"
    calib.write_text(json.dumps(fit))
    out = tmp_path / "m.json"
    base = [sys.executable, "-m", "hmc", "master", "--tables", str(syn_dir), "--xf", "0.5",
            "--cells", "32", "--no-grid-error", "--out", str(out)]
    r = subprocess.run(base + ["--calibration", str(calib)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    j = json.loads(out.read_text())
    assert j["n0"] == fit["n0"]["n0"] and j["xi"] == fit["xi"]["xi"]
    assert j["calibration"] == str(calib)
    for extra, what in ((["--calibration", str(calib), "--n0", "0.03"], "do not pass"),
                        ([], "give --n0 and --xi, or --calibration"),
                        (["--calibration", str(tmp_path / "none.json")], "no such file")):
        r = subprocess.run(base + extra, capture_output=True, text=True)
        assert r.returncode == 2 and what in r.stderr and r.stderr.count("\n") == 1, r.stderr
