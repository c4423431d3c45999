"""Mesh convergence of the shear scene: D, θ, S_yy at nsub 1–4 with a Richardson estimate.

    python benchmarks/shear_convergence.py [--ca 0.2 0.5] [--nsub 1 2 3 4] [--strain 10]

Writes results/benchmarks/shear_convergence.csv (one row per Ca × nsub, plus
a row ``nsub = inf`` with the Richardson extrapolation from the three finest
levels, h ∝ 2^-nsub, and its observed order p).
"""
import argparse
from pathlib import Path

from _common import richardson, write_csv

from bie.scenes.shear import run_shear


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--ca", type=float, nargs="+", default=[0.2, 0.5])
    ap.add_argument("--nsub", type=int, nargs="+", default=[1, 2, 3, 4])
    ap.add_argument("--strain", type=float, default=10.0)
    ap.add_argument("--out", type=Path, default=Path("results/benchmarks/shear_convergence.csv"))
    a = ap.parse_args()
    rows = []
    for ca in a.ca:
        res = []
        for n in a.nsub:
            s = run_shear(ca, nsub=n, strain=a.strain)
            row = {"ca": ca, "nsub": n, "D": s["D"], "theta_deg": s["theta_deg"],
                   "S_yy": s["stresslet"][1][1], "D_drift": s["D_drift"],
                   "volume_removed": s["volume_removed"], "steps": s["steps"],
                   "wall_s": s["wall_s"], "order_p": "", "extrap_error": ""}
            rows.append(row)
            res.append(row)
            print(row, flush=True)
        if len(res) >= 3:
            ext = {}
            for key in ("D", "theta_deg", "S_yy"):
                ext[key], p, err = richardson([r[key] for r in res])
                ext[f"p_{key}"], ext[f"err_{key}"] = p, err
            row = {"ca": ca, "nsub": "inf", "D": ext["D"], "theta_deg": ext["theta_deg"],
                   "S_yy": ext["S_yy"], "D_drift": "", "volume_removed": "", "steps": "",
                   "wall_s": "", "order_p": ext["p_D"], "extrap_error": ext["err_D"]}
            rows.append(row)
            print(row, flush=True)
    write_csv(a.out, rows)


if __name__ == "__main__":
    main()
