"""Accuracy against run time of the two hmc solvers (benchmark issue, hmc part).

    python benchmarks/hmc_accuracy_vs_cost.py [--tables DIR] [--xf 0.5] [--threads 2]
           [--out results/benchmarks/hmc_accuracy_vs_cost.pdf]

* sampler: d̂ statistical error (batch means, both species) against wall time, N_p = 100,
  ``--threads`` replicas on as many threads, strain per replica 1e4 … 3.2e5;
* master equation: grid error of d̂ against wall time, cells 32 … 512, the reference being
  the Richardson extrapolation of the two finest grids (second order).

Without ``--tables`` the synthetic tables of the tests are used.  Writes the PDF and a CSV
of every point beside it.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

from _common import add_hmc_arguments, hmc_tables, write_csv

from hmc import master, sampler
from hmc.model import suspension


def main():
    ap = argparse.ArgumentParser()
    add_hmc_arguments(ap)
    ap.add_argument("--xf", type=float, default=0.5)
    ap.add_argument("--out", type=Path, default=Path("results/benchmarks/hmc_accuracy_vs_cost.pdf"))
    a = ap.parse_args()
    _, T = hmc_tables(a)
    model = suspension(T, a.xf, a.xi, "A")
    rows = []
    sampler.run(model, a.n0, 100, strain=2e3, seed=1, replicas=1, threads=1)   # JIT / cache load
    for strain in (1e4, 2e4, 4e4, 8e4, 1.6e5, 3.2e5):
        r = sampler.run(model, a.n0, 100, strain=strain, seed=7, replicas=a.threads,
                        threads=a.threads)
        for sp in model.species:
            rows.append({"solver": "sampler", "setting": strain, "species": sp,
                         "dhat": r["dhat"][sp], "error": r["dhat_err"][sp],
                         "reliable": r["error_reliable"], "wall_s": r["wall_time_s"]})
        print(rows[-2:], flush=True)
    res = {}
    for cells in (32, 64, 128, 256, 512):
        t = time.perf_counter()
        m = master.solve(model, a.n0, cells=cells)
        res[cells] = (m.dhat, time.perf_counter() - t)
    for sp in model.species:
        ref = res[512][0][sp] + (res[512][0][sp] - res[256][0][sp]) / 3.0
        for cells, (d, w) in res.items():
            rows.append({"solver": "master", "setting": cells, "species": sp, "dhat": d[sp],
                         "error": abs(d[sp] - ref), "reliable": True, "wall_s": w})
    print(rows[-10:])
    write_csv(a.out.with_suffix(".csv"), rows)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(8, 3.2))
    for ax, solver, xl in ((axes[0], "sampler", "HMC sampler (strain per replica)"),
                           (axes[1], "master", "master equation (cells)")):
        for sp, c in (("s", "tab:blue"), ("f", "tab:red")):
            pts = [r for r in rows if r["solver"] == solver and r["species"] == sp]
            ax.loglog([p["wall_s"] for p in pts], [max(p["error"], 1e-12) for p in pts], "o-",
                      color=c, label=f"{'stiff' if sp == 's' else 'floppy'}")
            for p in pts:
                ax.annotate(f"{p['setting']:g}", (p["wall_s"], max(p["error"], 1e-12)), fontsize=6)
        ax.axhline(0.005, color="grey", lw=0.8, ls="--", label="target 0.005")
        ax.set_xlabel("wall time [s] (2 cores)")
        ax.set_ylabel(r"error of $\hat d$" + (" (statistical)" if solver == "sampler" else " (grid)"))
        ax.set_title(xl + f", $X_f$ = {a.xf:g}", fontsize=9)
        ax.legend(fontsize=7)
    fig.tight_layout()
    a.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(a.out)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
