"""Differences between two suspension runs of the same start (time step, mesh, code version).

    python benchmarks/compare_series.py RUN_A RUN_B [--every 1]

Reads both runs' series.csv (hmc.observables columns) and prints, at their common records
every ``--every`` strain, the largest difference of the capsule centres (x, y separately), of
Taylor D, and d̂ of each species in both runs, with the largest y-displacement since the start
for scale.  Used for the dt factor 1 against 0.5 check (docs/design.md, section 3.7).
"""
from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np

from hmc.observables import dhat_series
from margio.tables import slit_width


def load(run: Path):
    with open(run / "series.csv") as fh:
        r = list(csv.DictReader(fh))
    a = np.array([[float(x[k]) for k in ("strain", "capsule", "species", "x", "y", "z", "D")]
                  for x in r])
    n = int(a[:, 1].max()) + 1
    a = a[: a.shape[0] // n * n]
    return a.reshape(-1, n, 7)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs=2, type=Path)
    p.add_argument("--every", type=float, default=1.0)
    p.add_argument("--confinement", type=float, default=0.197)
    a = p.parse_args()
    H = slit_width(a.confinement)
    x, y = load(a.runs[0]), load(a.runs[1])
    ta, tb = x[:, 0, 0], y[:, 0, 0]
    sp = x[0, :, 2].astype(int)
    print("strain  max|dx|   max|dy|   max|dD|   " + "  ".join(
        f"dhat_{'sf'[k]} (A, B)" for k in np.unique(sp)) + "   max y-displacement")
    for i, t in enumerate(ta):
        j = np.nonzero(np.abs(tb - t) < 1e-9)[0]
        if not j.size or abs(t / a.every - round(t / a.every)) > 1e-9:
            continue
        A, B = x[i], y[j[0]]
        d = [dhat_series(C[None, :, 4], sp, H)[1][0, q] for q in range(len(np.unique(sp)))
             for C in (A, B)]
        print(f"{t:6.2f}  {np.abs(A[:, 3] - B[:, 3]).max():.2e}  {np.abs(A[:, 4] - B[:, 4]).max():.2e}"
              f"  {np.abs(A[:, 6] - B[:, 6]).max():.2e}   "
              + "  ".join(f"{d[2 * q]:.5f} {d[2 * q + 1]:.5f}" for q in range(len(d) // 2))
              + f"   {np.abs(A[:, 4] - x[0, :, 4]).max():.3f}")


if __name__ == "__main__":
    main()
