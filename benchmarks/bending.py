"""Low-Ca capsules in shear with and without bending rigidity: is the steady shape steady?

    python benchmarks/bending.py --ca 0.02 --nsub 3 --bending 0 1e-3 --strain 20 [--threads 1]
                                 [--checkpoints results/benchmarks/bending_checkpoints]
    python benchmarks/bending.py --effect --bending 1e-4 1e-3 [--nsub 2]

``--effect``: what E_b does at the paper's Ca (0.2 stiff, 0.5 floppy): D (shear, strain
10), v_m (migrate at y0 = 2 from that shape) and Δ (collide δ = 0.5, ss and sf, from
the shapes), each against E_b = 0 on the same mesh; rows in
``results/benchmarks/bending_effect.csv``.

A neo-Hookean membrane without bending rigidity buckles under the compressive
tensions of low-Ca shear (Lac et al. 2004); a fine mesh resolves the wrinkles and
D drifts.  For each (Ca, nsub, E_b) one shear run to ``--strain``; a row records
D at the end, the range of D and θ over strain ≥ ``--settle`` (the shape has
settled long before: the relaxation time is ~Ca), the relative error of the
mean D against the small-deformation limit (25/12) Ca (Barthès-Biesel &
Rallison 1981), the steps and the wall time, or the blow-up message.  Rows are appended to
``results/benchmarks/bending.csv`` as each run ends (a rerun skips rows already
there), so a killed sweep keeps what it finished.  ``--checkpoints DIR``: each run keeps
its solver state there (every strain unit, and at Ctrl-C or SIGTERM); a rerun continues
a run whose checkpoint is there (``wall_s`` is then the sum over the sessions).
"""
import argparse
import csv
import time
from pathlib import Path

import numpy as np

from bie.errors import BieError
from bie.scenes.shear import run_shear

OUT = Path("results/benchmarks/bending.csv")
FIELDS = ["ca", "nsub", "bending", "strain", "D_end", "D_mean", "D_min", "D_max", "D_range_rel",
          "theta_min", "theta_max", "D_err_vs_25_12_Ca", "steps", "dt", "wall_s", "threads",
          "status"]


def done(path):
    if not path.is_file():
        return set()
    with open(path) as fh:
        return {(float(r["ca"]), int(r["nsub"]), float(r["bending"]), float(r["strain"]))
                for r in csv.DictReader(fh)}


def append(path, row):
    path.parent.mkdir(parents=True, exist_ok=True)
    new = not path.is_file()
    with open(path, "a", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=FIELDS)
        if new:
            w.writeheader()
        w.writerow(row)
        fh.flush()


def one(ca, nsub, eb, strain, settle, threads, checkpoints=None):
    row = {"ca": ca, "nsub": nsub, "bending": eb, "strain": strain, "threads": threads}
    t0 = time.perf_counter()
    ckpt = None
    if checkpoints is not None:
        # one per run; not the strain: a longer run continues a shorter one's state
        ckpt = Path(checkpoints) / f"ca{ca:g}_n{nsub}_eb{eb:g}.npz"
        ckpt.parent.mkdir(parents=True, exist_ok=True)
        if ckpt.is_file():
            print(f"continuing from {ckpt}", flush=True)
    try:
        s = run_shear(ca, nsub, strain, bending=eb, every=0.25,
                      progress=lambda m: print(m, flush=True), checkpoint=ckpt,
                      resume=ckpt is not None and ckpt.is_file())
    except BieError as e:
        row.update(status=f"failed: {e}", wall_s=round(time.perf_counter() - t0, 1))
        return row
    h = s["history"]
    t, d, th = (np.asarray(h[k]) for k in ("strain", "D", "theta_deg"))
    sel = t >= settle
    dm = float(d[sel].mean())
    row.update(D_end=s["D"], D_mean=dm, D_min=float(d[sel].min()), D_max=float(d[sel].max()),
               D_range_rel=float((d[sel].max() - d[sel].min()) / dm),
               theta_min=float(th[sel].min()), theta_max=float(th[sel].max()),
               D_err_vs_25_12_Ca=dm / (25.0 / 12.0 * ca) - 1.0, steps=s["steps"], dt=s["dt"],
               wall_s=round(s["wall_s"], 1), status="ok")
    return row


def effect(bendings, nsub, out):
    """Relative change of D, v_m and Δ at Ca 0.2 / 0.5 caused by each E_b (vs E_b = 0)."""
    import tempfile

    from bie.scenes.collide import run_collide
    from bie.scenes.migrate import run_migrate

    tmp = Path(tempfile.mkdtemp(prefix="bending_effect_"))
    rows = []
    base = {}
    for eb in [0.0] + [b for b in bendings if b != 0.0]:
        t0 = time.perf_counter()
        val = {}
        shapes = {}
        for sp, ca in (("s", 0.2), ("f", 0.5)):
            shapes[sp] = tmp / f"{sp}_{eb:g}.vtu"
            val[f"D_{sp}"] = run_shear(ca, nsub, 10.0, bending=eb, out=shapes[sp])["D"]
            val[f"vm_{sp}"] = run_migrate(ca, 2.0, nsub=nsub, shape=shapes[sp], bending=eb)["vm"]
        val["Delta_ss"] = run_collide(0.2, 0.2, 0.5, nsub=nsub, shapes=(shapes["s"], shapes["s"]),
                                      bending=eb)["Delta"][0]
        sf = run_collide(0.2, 0.5, 0.5, nsub=nsub, shapes=(shapes["s"], shapes["f"]), bending=eb)
        val["Delta_sf"], val["Delta_fs"] = sf["Delta"]
        if eb == 0.0:
            base = val
        row = {"bending": eb, "nsub": nsub, "wall_s": round(time.perf_counter() - t0, 1)}
        for k, v in val.items():
            row[k] = v
            row[f"{k}_rel"] = v / base[k] - 1.0
        rows.append(row)
        print(row, flush=True)
    from _common import write_csv

    write_csv(out, rows)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ca", type=float, nargs="+", default=[0.02])
    p.add_argument("--nsub", type=int, nargs="+", default=[3])
    p.add_argument("--bending", type=float, nargs="+", default=[0.0, 1e-3])
    p.add_argument("--strain", type=float, default=20.0)
    p.add_argument("--settle", type=float, default=2.0, help="strain after which D must be steady")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--out", type=Path, default=None)
    p.add_argument("--checkpoints", type=Path, default=None,
                   help="folder of the runs' solver states (a rerun continues them)")
    p.add_argument("--effect", action="store_true", help="effect of E_b at Ca 0.2 / 0.5 (nsub 2)")
    a = p.parse_args()
    import numba

    numba.set_num_threads(a.threads)
    if a.effect:
        effect(a.bending, a.nsub[0] if a.nsub != [3] else 2,
               a.out or OUT.with_name("bending_effect.csv"))
        return
    a.out = a.out or OUT
    have = done(a.out)
    for ca in a.ca:
        for nsub in a.nsub:
            for eb in a.bending:
                if (ca, nsub, eb, a.strain) in have:
                    print(f"skip Ca {ca} nsub {nsub} E_b {eb} strain {a.strain}: in {a.out}")
                    continue
                row = one(ca, nsub, eb, a.strain, a.settle, a.threads, a.checkpoints)
                append(a.out, row)
                print({k: row.get(k) for k in FIELDS}, flush=True)


if __name__ == "__main__":
    main()
