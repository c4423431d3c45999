"""Accuracy against run time of the three BI quantities that feed the tables.

    python benchmarks/accuracy_vs_cost.py [--quantities D vm Delta] [--max-nsub 4 4 3]
           [--out results/benchmarks/accuracy_vs_cost.pdf]

Quantities (docs/design.md, benchmark issue):

* ``D``     — Taylor deformation, shear scene, Ca 0.2, strain 8;
* ``vm``    — migration velocity, migrate scene, Ca 0.2, y0 = 2;
* ``Delta`` — Δ^{ss}, collide scene, Ca 0.2, δ = 0.5.

For each, three one-at-a-time sweeps about the default settings (nsub 2,
dt_factor = DT_FACTOR, Dunavant order 2): mesh level nsub = 1..max, time-step
factor × {½, 1, 2}, quadrature order {1, 2, 4}.  The reference is the
Richardson extrapolation in h ∝ 2^-nsub of the three finest mesh levels at
default dt and order; its own error estimate (|extrapolated − finest|) is
written beside it.  Every point (settings, value, |error|, wall time) goes to
the CSV next to the PDF; the fast and paper presets are marked on the plot.
Points already in that CSV (an interrupted or coarser run) are reused, so a
run can be extended (e.g. ``--max-nsub 4 4 3`` after ``4 3 3``) without
recomputing; ``--fresh`` ignores them.  Wall times are for the numba thread
count of the run (column ``threads``; set NUMBA_NUM_THREADS).
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numba

from _common import richardson, write_csv

from bie.quadrature import QuadratureOptions
from bie.scenes.collide import run_collide
from bie.scenes.migrate import run_migrate
from bie.scenes.shear import run_shear
from bie.solver import DT_FACTOR

CA = 0.2
PRESETS = {"fast": {"nsub": 2, "dt_factor": DT_FACTOR, "order": 2},
           "paper": {"nsub": 3, "dt_factor": DT_FACTOR, "order": 2}}


def _shape(nsub, folder):
    path = folder / f"shape_Ca{CA}_n{nsub}.vtu"
    if not path.exists():
        run_shear(CA, nsub=nsub, strain=10.0, out=path)
    return path


def evaluate(quantity, nsub, dt_factor, order, folder):
    """(value, wall seconds) of one quantity at one setting."""
    q = QuadratureOptions(order=order)
    shape = None if quantity == "D" else _shape(nsub, folder)   # shape cost not counted
    t = time.perf_counter()
    if quantity == "D":
        v = run_shear(CA, nsub=nsub, strain=8.0, dt_factor=dt_factor, quadrature=q)["D"]
    elif quantity == "vm":
        v = run_migrate(CA, 2.0, nsub=nsub, shape=shape, dt_factor=dt_factor, quadrature=q)["vm"]
    else:
        v = run_collide(CA, CA, 0.5, nsub=nsub, shapes=(shape, shape), dt_factor=dt_factor,
                        quadrature=q)["Delta"][0]
    return v, time.perf_counter() - t


def load_points(csv_path: Path) -> dict:
    """Points of an earlier (possibly interrupted) run: (quantity, nsub, f, order) → (value, wall)."""
    import csv

    if not csv_path.exists():
        return {}
    with open(csv_path) as fh:
        return {(r["quantity"], int(r["nsub"]), float(r["dt_factor"]), int(r["order"])):
                (float(r["value"]), float(r["wall_s"])) for r in csv.DictReader(fh)}


def sweep(quantity, max_nsub, folder, done=None):
    """One-at-a-time sweeps of one quantity; ``done`` holds points measured before."""
    rows = []
    seen = {k[1:]: v for k, v in (done or {}).items() if k[0] == quantity}

    def point(sweep_name, nsub, f, order):
        key = (nsub, f, order)
        if key not in seen:
            seen[key] = evaluate(quantity, nsub, f, order, folder)
            print(quantity, sweep_name, key, seen[key], flush=True)
        v, w = seen[key]
        rows.append({"quantity": quantity, "sweep": sweep_name, "nsub": nsub, "dt_factor": f,
                     "order": order, "value": v, "wall_s": w, "threads": numba.get_num_threads()})

    for n in range(1, max_nsub + 1):
        point("nsub", n, DT_FACTOR, 2)
    for f in (DT_FACTOR / 2, DT_FACTOR, 2 * DT_FACTOR):
        point("dt_factor", 2, f, 2)
    for o in (1, 2, 4):
        point("order", 2, DT_FACTOR, o)
    mesh_vals = [r["value"] for r in rows if r["sweep"] == "nsub"]
    ref, p, ref_err = richardson(mesh_vals)
    for r in rows:
        r.update(reference=ref, order_p=p, reference_error=ref_err,
                 error=abs(r["value"] - ref))
    return rows


def plot(rows, out: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    qs = list(dict.fromkeys(r["quantity"] for r in rows))
    labels = {"D": "Taylor D (shear, Ca 0.2)", "vm": r"$v_m$ (migrate, Ca 0.2, $y_0$=2)",
              "Delta": r"$\Delta^{ss}$ (collide, Ca 0.2, $\delta$=0.5)"}
    fig, axes = plt.subplots(1, len(qs), figsize=(4.2 * len(qs), 3.6), squeeze=False)
    marks = {"nsub": "o-", "dt_factor": "s--", "order": "^:"}
    for ax, q in zip(axes[0], qs):
        sub = [r for r in rows if r["quantity"] == q]
        for sw, m in marks.items():
            pts = sorted((r["wall_s"], max(r["error"], 1e-16), r) for r in sub if r["sweep"] == sw)
            ax.loglog([p[0] for p in pts], [p[1] for p in pts], m, label=f"vary {sw}")
            for w, e, r in pts:
                ax.annotate(f"{r['nsub']}/{r['dt_factor']:g}/{r['order']}", (w, e), fontsize=6)
        for name, ps in PRESETS.items():
            hit = [r for r in sub if all(r[k] == v for k, v in ps.items())]
            if hit:
                ax.loglog(hit[0]["wall_s"], max(hit[0]["error"], 1e-16), "*", ms=14,
                          label=f"{name} preset")
        ax.axhline(sub[0]["reference_error"], color="grey", lw=0.8,
                   label="reference error estimate")
        ax.set_xlabel(f"wall time [s] ({sub[0].get('threads', '?')} thread(s))")
        ax.set_ylabel("|error| against Richardson reference")
        ax.set_title(labels.get(q, q), fontsize=9)
        ax.legend(fontsize=6)
    fig.suptitle("accuracy against cost (labels: nsub / dt factor / Dunavant order)", fontsize=9)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quantities", nargs="+", default=["D", "vm", "Delta"],
                    choices=["D", "vm", "Delta"])
    ap.add_argument("--max-nsub", type=int, nargs="+", default=[4, 4, 3],
                    help="finest mesh level per quantity")
    ap.add_argument("--out", type=Path, default=Path("results/benchmarks/accuracy_vs_cost.pdf"))
    ap.add_argument("--fresh", action="store_true",
                    help="ignore the points of an earlier run in the CSV beside --out")
    a = ap.parse_args()
    done = {} if a.fresh else load_points(a.out.with_suffix(".csv"))
    folder = a.out.parent / "accuracy_shapes"
    folder.mkdir(parents=True, exist_ok=True)
    rows = []
    for q, mx in zip(a.quantities, a.max_nsub):
        rows += sweep(q, mx, folder, done)
        write_csv(a.out.with_suffix(".csv"), rows)                      # keep partial results
    plot(rows, a.out)
    print(f"wrote {a.out} and {a.out.with_suffix('.csv')}")


if __name__ == "__main__":
    main()
