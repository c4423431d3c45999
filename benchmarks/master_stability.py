"""Master equation: stability, symmetry breaking, positivity, grid error and their cost (prints figures).

    python benchmarks/master_stability.py [--cells 512 1024] [--tables DIR --n0 .. --xi ..]

Without --tables it uses the dense synthetic tables
(tests/hmc/test_hmc_master_stability.py: v_w = U/y^2, U_s 0.156, U_f 0.212;
Delta = A delta e^(-delta/0.7)), X_f = 0.5, case A, and prints

1. per grid: d-hat of the symmetric root and its largest eigenvalue, d-hat of the
   stable state reached from it, its slowest relaxation strain, min n (positive and
   central flux), wall time of solve / stability analysis / grid error;
2. the phi_v = 0.04 system (n0 0.026, xi 0.23) on the same tables: stable?, slowest
   eigenvalue, relaxation strain;
3. the cost of the stability analysis and grid error at 512 cells on the tests'
   smooth synthetic tables (the regime of the fast preset).

Writes results/benchmarks/master_stability.csv.
"""

from __future__ import annotations

import argparse
import tempfile
import time

from _common import write_csv

from hmc import master
from hmc import synthetic as syn
from hmc import tables as tb
from hmc.model import suspension
from hmc.synthetic import dense_tables


def timed(f, *a, **k):
    t = time.perf_counter()
    out = f(*a, **k)
    return out, time.perf_counter() - t


def one(model, n0, cells, label, rows):
    (r, t_solve) = timed(master.solve, model, n0, cells)
    g, t_grid = timed(master.grid_error, r)
    c = master.solve(model, n0, cells, flux="central", stability_check=False)
    st = r.stability
    sym = r.symmetric
    d = lambda x: f"({x['s']:.5f}, {x['f']:.5f})"  # noqa: E731
    if sym:
        print(f"[{label}] {cells} cells: symmetric d-hat {d(sym['dhat'])}, max Re lambda "
              f"{sym['stability']['max_eig']:+.3e}/strain (unstable, e-folding {1 / sym['stability']['max_eig']:.3g}"
              f" strain) -> stable d-hat {d(r.dhat)}, max Re lambda {st['max_eig']:+.3e}")
    else:
        print(f"[{label}] {cells} cells: d-hat {d(r.dhat)}, max Re lambda {st['max_eig']:+.3e}/strain "
              f"({'stable' if st['stable'] else 'UNSTABLE'})")
    print(f"      relaxation strain {st['relaxation_strain']:.3g} (advised HMC strain {master.STRAIN_PER_TAU:g} tau = "
          f"{master.STRAIN_PER_TAU * st['relaxation_strain']:.3g}); grid err {g['dhat_grid_err']['s']:.1e}, "
          f"{g['dhat_grid_err']['f']:.1e} (same branch: {g['same_branch']}); min n/max n {r.min_density:.2e} "
          f"(central flux: {c.min_density:.2e}, d-hat {d(c.dhat)})")
    eig_t = st["wall_time_s"] + (sym["stability"]["wall_time_s"] if sym else 0.0)
    print(f"      wall: solve incl. stability {t_solve:.2f} s (eigen-analysis {eig_t:.3f} s), grid error {t_grid:.2f} s")
    rows.append({"case": label, "cells": cells, "dhat_s": r.dhat["s"], "dhat_f": r.dhat["f"],
                 "sym_dhat_s": sym["dhat"]["s"] if sym else "", "sym_dhat_f": sym["dhat"]["f"] if sym else "",
                 "sym_max_eig": sym["stability"]["max_eig"] if sym else "", "max_eig": st["max_eig"],
                 "relaxation_strain": st["relaxation_strain"], "grid_err_s": g["dhat_grid_err"]["s"],
                 "grid_err_f": g["dhat_grid_err"]["f"], "min_density": r.min_density,
                 "min_density_central": c.min_density, "solve_s": t_solve, "eig_s": eig_t, "grid_err_s_wall": t_grid})


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--cells", type=int, nargs="+", default=[512, 1024])
    p.add_argument("--tables", default=None)
    p.add_argument("--n0", type=float, default=0.093)
    p.add_argument("--xi", type=float, default=0.63)
    a = p.parse_args()
    folder = a.tables or dense_tables(tempfile.mkdtemp(prefix="dense_"))
    T = tb.load_tables(folder, 0.197)
    master.solve(suspension(T, 0.5, a.xi, "A"), a.n0, 32)  # numba cache
    rows = []
    for cells in a.cells:
        one(suspension(T, 0.5, a.xi, "A"), a.n0, cells, "dense", rows)
    one(suspension(T, 0.5, 0.23, "A"), 0.026, 512, "phi04", rows)
    smooth = tb.load_tables(syn.synthetic_tables(tempfile.mkdtemp(prefix="syn_")), 0.197)
    one(suspension(smooth, 0.5, 0.23, "A"), 0.026, 512, "smooth_phi04", rows)
    write_csv("results/benchmarks/master_stability.csv", rows)


if __name__ == "__main__":
    main()
