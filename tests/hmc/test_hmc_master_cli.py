"""``python -m hmc master``: stability, grid error, n-hat normalisation and exit codes in the CLI."""

import json
import subprocess
import sys

import numpy as np
import pytest

from hmc import cli, master
from hmc import tables as tb
from hmc.model import suspension

from hmc.synthetic import N0_DENSE, XI_DENSE, dense_tables

H = 2 / 0.197


def _run(args):
    return subprocess.run([sys.executable, "-m", "hmc", *args], capture_output=True, text=True)


def _args(tables, out, *extra, n0="0.026", xi="0.23"):
    return ["master", "--tables", str(tables), "--xf", "0.5", "--n0", n0, "--xi", xi, "--out", str(out), *extra]


def test_not_converged_exits_1(syn_dir, tmp_path):
    # a run that fails is exit 1, bad input exit 2
    out = tmp_path / "m.json"
    r = _run(_args(syn_dir, out, "--cells", "32", "--max-steps", "1"))
    assert r.returncode == 1, r.stderr
    assert r.stderr.count("\n") == 1 and "not converged" in r.stderr and "Traceback" not in r.stderr
    assert not out.exists()
    r = _run(_args(syn_dir, out, "--cells", "33"))  # odd: no half grid for the grid error
    assert r.returncode == 2 and "--cells" in r.stderr and not out.exists()
    r = _run(_args(syn_dir, out, "--max-steps", "0"))
    assert r.returncode == 2 and "--max-steps" in r.stderr


def test_master_json_stability_and_grid_error(syn_dir, tmp_path):
    out = tmp_path / "m.json"
    assert cli.main(_args(syn_dir, out, "--cells", "128", "--bins", "32")) == 0
    d = json.loads(out.read_text())
    assert d["flux"] == "positive" and d["converged"]
    # n-hat as the paper defines it: mean H/(H - 2a) over the accessible cells and bins
    for s in ("s", "f"):
        assert np.mean(d["nhat"][s]) == pytest.approx(H / (H - 2), rel=1e-10)
        assert np.mean(d["nhat_binned"][s]) == pytest.approx(H / (H - 2), rel=1e-10)
    assert d["nhat_symmetrized"] is False
    st = d["stability"]
    assert st["stable"] and st["max_eig"] < 0 and d["symmetry_broken"] is False
    assert "symmetric" not in d
    assert st["relaxation_strain"] == pytest.approx(1 / abs(st["slowest_stable_eig"]))
    assert d["advised_strain"] == pytest.approx(master.STRAIN_PER_TAU * st["relaxation_strain"])
    # grid error: the 64-cell solve, Richardson; it brackets the 256-cell answer's distance
    g = d["grid_error"]
    assert g["cells"] == [64, 128] and g["same_branch"]
    assert set(d["dhat_grid_err"]) == {"s", "f"}
    fine = master.solve(suspension(tb.load_tables(syn_dir, 0.197), 0.5, 0.23, "A"), 0.026, 256,
                        stability_check=False)
    for s in ("s", "f"):
        assert g["dhat"][s][1] == d["dhat"][s]
        assert d["dhat_grid_err"][s] == pytest.approx(abs(g["dhat"][s][1] - g["dhat"][s][0]) / 3)
        # the estimate is of the right size: the 128 -> 256 change is ~3/4 of the 128-cell error
        assert 0.5 < abs(fine.dhat[s] - d["dhat"][s]) / (0.75 * d["dhat_grid_err"][s]) < 2
    # options off
    out2 = tmp_path / "m2.json"
    assert cli.main(_args(syn_dir, out2, "--cells", "64", "--no-stability", "--no-grid-error")) == 0
    d2 = json.loads(out2.read_text())
    assert "stability" not in d2 and "dhat_grid_err" not in d2


def test_master_cli_dense_case_reports_both_states(tmp_path):
    tables = dense_tables(tmp_path / "dense")
    out = tmp_path / "m.json"
    assert cli.main(_args(tables, out, "--cells", "512", n0=str(N0_DENSE), xi=str(XI_DENSE))) == 0
    d = json.loads(out.read_text())
    assert d["symmetry_broken"] is True
    assert d["symmetric"]["max_eig"] > 0 and not d["symmetric"]["stable"]
    assert d["stable"]["stable"] and d["stable"]["max_eig"] <= master.ZERO_EIG
    assert d["dhat"]["f"] > d["symmetric"]["dhat"]["f"]
    # the coarse half grid (256 cells) has no broken branch: the estimate says so
    assert d["grid_error"]["same_branch"] is False
    nf = np.array(d["nhat"]["f"])
    assert np.abs(nf - nf[::-1]).max() > 1.0  # unsymmetrised


def test_ctrl_c_stops_the_transient_with_one_line_and_no_output(syn_dir, tmp_path):
    """SIGINT to `python -m hmc master --transient` on 2048 cells (a minute or more of BDF steps,
    each with a dense 4096 x 4096 Jacobian): exit 130, one line, no JSON."""
    from ._signals import interrupt_while_running

    out = tmp_path / "m.json"
    code, err, _ = interrupt_while_running(_args(syn_dir, out, "--cells", "2048", "--transient", "1e5", "--every", "100"))
    assert code == 130, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "interrupted" in lines[0], err
    assert not out.exists()
