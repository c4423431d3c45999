"""The master equation in time against a B suspension's d̂_α(t), over a grid of (n0, ξ).

    NUMBA_NUM_THREADS=1 python benchmarks/transient_fit.py \\
        --runs data/suspension/phi12_xf0.5_n24_nsub2_r0.25_strat_s{2,3,4,5} \\
        --tables results/tables --n0 0.1071 0.093 --xi 0 0.077 0.2 0.4 0.63 0.8 1 \\
        --out data/benchmarks/transient_fit_phi12_xf0.5.csv

A steady-state calibration (hmc.calibrate.calibrate) fits n0 and ξ to windowed means of
d̂_α; this asks which (n0, ξ) the approach to the steady state prefers.  The B curve is the
seeds' mean d̂_α(t) on their common records (hmc.suspension_runs.seed_dhat_series) with the
standard error over seeds; the model starts from the seeds' first-record centres
(hmc.suspension_runs.start_profile) and is compared every ``--stride`` records
(hmc.calibrate.transient_misfit).  Per (n0, ξ) the CSV row holds the rms misfit per species,
the mean χ² per compared point (a shape measure: the records are correlated), and both d̂
averaged over ``--late`` to the end, model and B, the model's d̂ at the end and its steady
state.  A JSON beside it records the command, commit, runs and wall time.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from _common import write_csv
from hmc import calibrate as cal
from hmc import suspension_runs as sruns
from margio import runfolder
from hmc import tables as tb
from hmc.model import present_species
from margio.files import source_commit
from margio.tables import slit_width


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", nargs="+", required=True, help="suspension run folders (one X_f)")
    p.add_argument("--tables", required=True, help="hmc tables folder (migration_*.csv, ...)")
    p.add_argument("--n0", type=float, nargs="+", required=True)
    p.add_argument("--xi", type=float, nargs="+", required=True)
    p.add_argument("--cells", type=int, default=512)
    p.add_argument("--stride", type=int, default=10, help="compare every stride-th record")
    p.add_argument("--late", type=float, default=150.0, help="strain from which the late means run")
    p.add_argument("--out", required=True, help="CSV (a .json with the provenance beside it)")
    a = p.parse_args()
    t0 = time.perf_counter()
    series = [runfolder.read_series(Path(r) / "series.csv") for r in a.runs]
    rec = runfolder.run_record(a.runs[0])[1]     # provenance.json, summary.json or the checkpoint
    cfg = rec.get("config", rec)
    if "xf" not in cfg:
        sys.exit(f"transient_fit: {a.runs[0]} does not record its X_f (no provenance, summary or checkpoint)")
    conf = float(cfg.get("confinement", 0.197))
    xf = float(cfg["xf"])
    H = slit_width(conf)
    t, kinds, mean, err = sruns.seed_dhat_series(series, H)
    if err is None:
        sys.exit("transient_fit: needs >= 2 runs for the errors")
    keys = [sruns.SPECIES_KEYS[int(k)] for k in kinds]
    d = {a_: mean[:, i] for i, a_ in enumerate(keys)}
    e = {a_: err[:, i] for i, a_ in enumerate(keys)}
    init = sruns.start_profile(series, H)
    T = tb.load_tables(a.tables, conf, species=present_species(xf))
    late = t >= a.late
    rows = []
    for n0 in a.n0:
        for xi in a.xi:
            s = time.perf_counter()
            m = cal.transient_misfit(T, xf, n0, xi, t, d, e, init, cells=a.cells, stride=a.stride)
            row = {"n0": n0, "xi": xi, "chi2_per_point": m["chi2_per_point"], "points": m["points"]}
            for k in keys:
                row[f"rms_{k}"] = m["rms"][k]
                row[f"late_model_{k}"] = float(m["model"][k][late].mean())
                row[f"late_B_{k}"] = float(d[k][late].mean())
                row[f"end_model_{k}"] = float(m["model"][k][-1])
            steady = cal.model_dhat(T, xf, xi, n0, a.cells)
            for k in keys:
                row[f"steady_model_{k}"] = float(steady[k])
            rows.append(row)
            print(f"n0 {n0:.4g} xi {xi:.3g}: chi2/pt {m['chi2_per_point']:.3g}, rms "
                  + ", ".join(f"{k} {m['rms'][k]:.4f}" for k in keys)
                  + f" [{time.perf_counter() - s:.1f} s]", flush=True)
    write_csv(a.out, rows)
    Path(a.out).with_suffix(".json").write_text(json.dumps({
        "command": "python benchmarks/transient_fit.py " + " ".join(sys.argv[1:]),
        "commit": source_commit(), "runs": a.runs, "records": int(t.size), "strain_end": float(t[-1]),
        "xf": xf, "cells": a.cells, "stride": a.stride, "late": a.late,
        "wall_s": time.perf_counter() - t0}, indent=1) + "\n")


if __name__ == "__main__":
    main()
