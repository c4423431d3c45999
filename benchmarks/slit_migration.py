"""Slit migration v_m(y0) against the superposed two-wall value v_w(y0) − v_w(H − y0).

    NUMBA_NUM_THREADS=1 python benchmarks/slit_migration.py --ca 0.2 --y0 2 3 --nsub 2
    NUMBA_NUM_THREADS=1 python benchmarks/slit_migration.py --ca 0.2 --y0 2 --box-factor 4

Writes results/benchmarks/slit_migrate/*.json (one migrate summary per run) and
appends a row per height to results/benchmarks/slit_migration.csv: Ca, nsub,
y0, box, v_m slit, v_w(y0), v_w(H − y0), superposed, relative correction, wall times.
"""
from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path

from bie.scenes.migrate import run_migrate

OUT = Path("results/benchmarks")


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--ca", type=float, default=0.2)
    p.add_argument("--y0", type=float, nargs="+", default=[1.5, 2.0, 3.0, 4.0])
    p.add_argument("--nsub", type=int, default=2)
    p.add_argument("--confinement", type=float, default=0.197)
    p.add_argument("--box-factor", type=float, default=2.0, help="box = factor · H")
    p.add_argument("--no-wall", action="store_true", help="slit runs only")
    a = p.parse_args()
    H = 2.0 / a.confinement
    runs = OUT / "slit_migrate"
    runs.mkdir(parents=True, exist_ok=True)
    common = dict(nsub=a.nsub, progress=None)

    def run(tag, **kw):
        path = runs / f"{tag}.json"
        if path.exists():
            return json.loads(path.read_text())
        t = time.perf_counter()
        s = run_migrate(a.ca, **common, **kw)
        s.pop("history")
        s["wall_s"] = time.perf_counter() - t
        path.write_text(json.dumps(s, indent=1))
        print(tag, s["vm"], f"{s['wall_s']:.0f} s", flush=True)
        return s

    rows = []
    for y0 in a.y0:
        box = a.box_factor * H
        sl = run(f"slit_ca{a.ca}_n{a.nsub}_y{y0}_L{box:.1f}", y0=y0, geometry="slit",
                 confinement=a.confinement, box=box)
        row = {"ca": a.ca, "nsub": a.nsub, "y0": y0, "H": H, "box": box, "vm_slit": sl["vm"],
               "slit_converged": sl["converged"], "slit_wall_s": sl["wall_s"]}
        if not a.no_wall:
            lo = run(f"wall_ca{a.ca}_n{a.nsub}_y{y0}", y0=y0)
            hi = run(f"wall_ca{a.ca}_n{a.nsub}_y{H - y0:.4f}", y0=H - y0)
            sup = lo["vm"] - hi["vm"]
            row.update(vw_y0=lo["vm"], vw_H_minus_y0=hi["vm"], vm_superposed=sup,
                       correction=(sl["vm"] - sup) / sup,
                       wall_converged=bool(lo["converged"] and hi["converged"]),
                       wall_s=lo["wall_s"] + hi["wall_s"])
        rows.append(row)
        print(json.dumps(row), flush=True)
    path = OUT / "slit_migration.csv"
    new = not path.exists()
    keys = sorted({k for r in rows for k in r})
    with path.open("a", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        if new:
            w.writeheader()
        w.writerows(rows)


if __name__ == "__main__":
    main()
