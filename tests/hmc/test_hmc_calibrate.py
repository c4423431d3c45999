"""hmc.calibrate: the paper's calibration of n0 and xi, as a synthetic round trip."""
import json
import subprocess
import sys

import numpy as np
import pytest

from hmc import calibrate as cal

N0, XI, XF, ERR, CELLS = 0.026, 0.23, 0.5, 0.005, 64


@pytest.fixture(scope="module")
def truth(syn_tables):
    """d-hat that the master equation itself gives at the known (n0, xi)."""
    pure = cal.model_dhat(syn_tables, 0.0, 1.0, N0, CELLS)["s"]
    mix = cal.model_dhat(syn_tables, XF, XI, N0, CELLS)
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


@pytest.fixture(scope="module")
def joint(syn_tables, truth):
    """n0 and xi together from the X_f = 0.5 mixture alone (no pure stiff suspension)."""
    _, mix = truth
    return cal.fit_joint(syn_tables, [(XF, "s", mix["s"], ERR), (XF, "f", mix["f"], ERR)],
                         cells=CELLS)


def test_joint_round_trip_from_the_mixture_alone(joint):
    """The two d-hat of one mixture determine both parameters: exact model data give them
    back to far below their stated errors."""
    n, x = joint["n0"], joint["xi"]
    assert abs(n["n0"] - N0) <= 1e-3 * n["n0_err"] and abs(x["xi"] - XI) <= 1e-3 * x["xi_err"]
    assert x["chi2"] < 1e-8 and not x["on_bound"] and joint["dof"] == 0
    assert 0 < n["n0_err"] < N0 and 0 < x["xi_err"] < 1 and -1 < joint["correlation"] < 1


def test_joint_errors_are_the_response_to_the_data_errors(syn_tables, truth, joint):
    """Moving each mixture d-hat by its error and refitting moves (n0, xi) by amounts whose
    quadrature sums are the stated errors (15 %), and the sign of their product is the stated
    correlation's: the covariance is what linear propagation through the model says."""
    _, mix = truth
    shifts = []
    for a in ("s", "f"):
        d = dict(mix)
        d[a] += ERR
        r = cal.fit_joint(syn_tables, [(XF, "s", d["s"], ERR), (XF, "f", d["f"], ERR)],
                          cells=CELLS)
        shifts.append((r["n0"]["n0"] - N0, r["xi"]["xi"] - XI))
    sn = (shifts[0][0] ** 2 + shifts[1][0] ** 2) ** 0.5
    sx = (shifts[0][1] ** 2 + shifts[1][1] ** 2) ** 0.5
    assert sn == pytest.approx(joint["n0"]["n0_err"], rel=0.15)
    assert sx == pytest.approx(joint["xi"]["xi_err"], rel=0.15)
    cov = shifts[0][0] * shifts[0][1] + shifts[1][0] * shifts[1][1]
    assert cov / (sn * sx) == pytest.approx(joint["correlation"], abs=0.15)


def test_joint_with_the_pure_suspension_agrees_with_the_two_step_fit(syn_tables, truth, fit):
    """On exact data both ways give the same parameters; the joint fit, using all three
    d-hat, states errors no larger than the two-step's."""
    pure, mix = truth
    j = cal.fit_joint(syn_tables, cal.points((pure, ERR), (XF, mix["s"], ERR, mix["f"], ERR)),
                      cells=CELLS)
    assert j["n0"]["n0"] == pytest.approx(fit["n0"]["n0"], rel=1e-6)
    assert j["xi"]["xi"] == pytest.approx(fit["xi"]["xi"], abs=1e-5)
    assert j["dof"] == 1 and j["n0"]["n0_err"] <= fit["n0"]["n0_err"]
    assert j["xi"]["xi_err"] <= fit["xi"]["xi_err"]


def test_joint_refuses_what_cannot_determine_xi(syn_tables):
    with pytest.raises(ValueError, match="mixture"):
        cal.fit_joint(syn_tables, [(0.0, "s", 0.4, ERR), (1.0, "f", 0.3, ERR)], cells=CELLS)
    with pytest.raises(ValueError, match="at least two"):
        cal.fit_joint(syn_tables, [(0.5, "s", 0.4, ERR)], cells=CELLS)
    with pytest.raises(ValueError, match="absent"):
        cal.fit_joint(syn_tables, [(0.0, "f", 0.4, ERR), (0.5, "s", 0.4, ERR)], cells=CELLS)
    with pytest.raises(ValueError, match="error of s at X_f = 0.5 must be > 0"):
        cal.fit_joint(syn_tables, [(0.5, "s", 0.4, 0.0), (0.5, "f", 0.3, ERR)], cells=CELLS)


def test_cli_joint(syn_dir, truth, tmp_path):
    """`calibrate --joint --mixture ...` without --pure; without --joint, --pure is needed."""
    _, mix = truth
    out = tmp_path / "j.json"
    base = [sys.executable, "-m", "hmc", "calibrate", "--tables", str(syn_dir), "--cells",
            str(CELLS), "--out", str(out), "--mixture", str(XF), str(mix["s"]), str(ERR),
            str(mix["f"]), str(ERR)]
    r = subprocess.run(base + ["--joint"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    j = json.loads(out.read_text())
    assert j["method"] == "joint" and j["pure"] is None
    assert j["n0"]["n0"] == pytest.approx(N0, rel=1e-6) and j["xi"]["xi"] == pytest.approx(XI, abs=1e-5)
    out.unlink()
    r = subprocess.run(base, capture_output=True, text=True)
    assert r.returncode == 2 and "--joint" in r.stderr and r.stderr.count("\n") == 1
    assert not out.exists()


def test_pulls_test_the_calibration_only_where_it_was_not_fitted():
    """(B - model)/B error for every B statistics outside fit_xf, per species present."""
    c = {"n0": {"n0": 0.09}, "xi": {"xi": 0.4}, "fit_xf": [0.0, 0.5]}
    assert cal.parameters(c) == (0.09, 0.4)
    stats = [{"xf": 0.0, "dhat": {"s": 0.3}, "dhat_err": {"s": 0.01}},
             {"xf": 0.75, "dhat": {"s": 0.40, "f": 0.30}, "dhat_err": {"s": 0.01, "f": 0.02}},
             {"xf": 1.0, "dhat": {"f": 0.33}, "dhat_err": {"f": 0.005}}]
    model = {0.0: {"s": 0.9}, 0.75: {"s": 0.38, "f": 0.31}, 1.0: {"f": 0.34}}
    got = cal.pulls(c, stats, model)
    assert [(x, a) for x, a, _ in got] == [(0.75, "s"), (0.75, "f"), (1.0, "f")]
    assert [p for *_, p in got] == pytest.approx([2.0, -0.5, -2.0])


@pytest.fixture(scope="module")
def measured_transient(syn_tables):
    """d-hat(t) that the master equation in time itself gives at the known (n0, xi), from a
    start with the stiff capsules near the walls and the floppy ones at the centre."""
    from hmc import master
    from hmc.model import suspension
    from hmc.observables import kernel_profile
    from margio.tables import slit_width

    H = slit_width(0.197)
    init = {"s": kernel_profile(np.array([1.5, 2.0, H - 2.0, H - 1.5]), H, 0.5),
            "f": kernel_profile(np.array([H / 2 - 0.5, H / 2 + 0.5]), H, 0.5)}
    r = master.transient(suspension(syn_tables, XF, XI), N0, 400.0, every=10.0, cells=CELLS,
                         nhat_init=init)
    err = {a: np.full(r["strain"].size, ERR) for a in "sf"}
    return r["strain"], r["dhat"], err, init


def test_transient_misfit_vanishes_at_the_parameters_that_made_the_data(syn_tables, measured_transient):
    t, d, e, init = measured_transient
    at = cal.transient_misfit(syn_tables, XF, N0, XI, t, d, e, init, cells=CELLS, stride=1)
    assert max(at["rms"].values()) < 1e-9 and at["chi2_per_point"] < 1e-12
    assert at["points"] == t.size and at["mass_error"] < 1e-10
    # the misfit grows on either side of the true xi, and with a wrong n0
    side = [cal.transient_misfit(syn_tables, XF, N0, xi, t, d, e, init, cells=CELLS)
            for xi in (0.0, 0.6)]
    assert all(s["chi2_per_point"] > 1 for s in side)   # 2.0 and 5.4 when written
    off = cal.transient_misfit(syn_tables, XF, 1.5 * N0, XI, t, d, e, init, cells=CELLS)
    assert off["chi2_per_point"] > 1, off["chi2_per_point"]
    # and its minimum over xi is the true xi
    from scipy.optimize import minimize_scalar

    best = minimize_scalar(lambda x: cal.transient_misfit(syn_tables, XF, N0, x, t, d, e, init,
                                                          cells=CELLS)["chi2_per_point"],
                           bounds=(0, 1), method="bounded", options={"xatol": 1e-5})
    assert abs(best.x - XI) < 1e-3
    # without errors: the rms only
    assert cal.transient_misfit(syn_tables, XF, N0, XI, t, d, None, init, cells=CELLS)[
        "chi2_per_point"] is None


def test_transient_misfit_refuses_what_it_cannot_compare(syn_tables, measured_transient):
    t, d, e, init = measured_transient
    with pytest.raises(ValueError, match="increasing"):
        cal.transient_misfit(syn_tables, XF, N0, XI, t[::-1], d, e, init, cells=CELLS)
    with pytest.raises(ValueError, match="species"):
        cal.transient_misfit(syn_tables, 0.0, N0, XI, t, d, e, None, cells=CELLS)
    with pytest.raises(ValueError, match="errors of"):
        cal.transient_misfit(syn_tables, XF, N0, XI, t, d, {a: 0 * v for a, v in e.items()}, init,
                             cells=CELLS)
    with pytest.raises(ValueError, match="errors for"):
        cal.transient_misfit(syn_tables, XF, N0, XI, t, d, {"s": e["s"]}, init, cells=CELLS)
    bad = {**d, "s": np.where(np.arange(t.size) == 3, np.nan, d["s"])}
    with pytest.raises(ValueError, match="finite"):
        cal.transient_misfit(syn_tables, XF, N0, XI, t, bad, e, init, cells=CELLS)


def test_a_full_disk_at_the_end_of_a_calibration_is_named(syn_dir, truth, tmp_path, monkeypatch, capsys):
    """The fit is done, its JSON cannot be written: one line naming the file, exit 1, no file."""
    import errno
    import os

    import margio.files as mf
    from hmc.cli import main

    def full(*a, **k):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    pure, mix = truth
    out = tmp_path / "c.json"
    monkeypatch.setattr(mf.tempfile, "mkstemp", full)
    assert main(["calibrate", "--tables", str(syn_dir), "--cells", str(CELLS), "--out", str(out), "--pure",
                 str(pure), str(ERR), "--mixture", str(XF), str(mix["s"]), str(ERR), str(mix["f"]), str(ERR)]) == 1
    assert capsys.readouterr().err.strip().splitlines()[-1] == \
        f"python -m hmc calibrate: error: no space left on device writing {out}"
    assert not out.exists()
