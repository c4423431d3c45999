"""``python -m benchmarks hmc transient-fit`` on two committed B runs and the synthetic tables: it
runs, its sidecar records the runs, and its rows are the misfits that
hmc.calibrate.transient_misfit gives."""
import csv

import numpy as np

from hmc import calibrate as cal
from hmc import suspension_runs as sruns
from margio import runfolder
from margio.tables import slit_width
from tests._bench import ROOT, run_benchmark, sidecar

RUNS = [ROOT / f"data/suspension/phi12_xf0.5_n24_nsub2_r0.25_strat_s{s}" for s in (2, 3)]


def test_transient_fit_script_writes_the_misfits_of_each_grid_point(syn_dir, syn_tables, tmp_path):
    out = tmp_path / "tf.csv"
    run_benchmark("hmc", "transient-fit", "--runs", *RUNS, "--tables", syn_dir, "--n0", "0.1",
                  "--xi", "0", "0.5", "--cells", "32", "--out", out, cwd=tmp_path)
    rows = list(csv.DictReader(open(out)))
    assert [(float(x["n0"]), float(x["xi"])) for x in rows] == [(0.1, 0.0), (0.1, 0.5)]
    run = sidecar(out)["runs"][-1]
    assert run["details"]["records"] == 601 and run["details"]["xf"] == 0.5
    assert "hmc transient-fit" in run["command"] and run["status"] == "finished"
    # the same misfit through the library
    H = slit_width(0.197)
    series = [runfolder.read_series(d / "series.csv") for d in RUNS]
    t, _, mean, err = sruns.seed_dhat_series(series, H)
    m = cal.transient_misfit(syn_tables, 0.5, 0.1, 0.5, t, {"s": mean[:, 0], "f": mean[:, 1]},
                             {"s": err[:, 0], "f": err[:, 1]}, sruns.start_profile(series, H), cells=32)
    assert np.isclose(float(rows[1]["chi2_per_point"]), m["chi2_per_point"], rtol=1e-9)
    assert np.isclose(float(rows[1]["rms_f"]), m["rms"]["f"], rtol=1e-9)
    assert float(rows[0]["chi2_per_point"]) != float(rows[1]["chi2_per_point"])
