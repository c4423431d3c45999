"""The boundary-integral solver in free space and near one wall: speed, convergence, time step, scenes.

    python -m benchmarks bie NAME [options]      (python -m benchmarks bie NAME --help)

* ``speed``: one single-layer velocity evaluation (production quadrature), membrane forces;
* ``shear-convergence``: D, θ, S_yy of the shear scene against the mesh, Richardson limit;
* ``dt-sweep``: the largest stable time step of the explicit membrane dynamics;
* ``accuracy-vs-cost``: error of D, v_m, Δ against wall time over mesh, dt and quadrature;
* ``bending``: low-Ca shear with and without bending rigidity (``--effect``: what E_b does at
  the paper's Ca);
* ``migration``, ``collision``, ``timing``, ``resolution``: the migrate and collide scenes'
  figures, their cost, the table's δ grid;
* ``rigid``, ``rigid-summary``: the nearly rigid pair and its mesh convergence per Ca;
* ``collide-dt``: a pair collision's Δ by scheme and dt factor;
* ``repulsion``: the effect of the short-range repulsion.

Each writes its CSV under ``results/benchmarks/`` (the committed ones are in
``data/benchmarks/``, their provenance in the sidecars beside them) or prints its figures.
"""
from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import numba
import numpy as np

from bie import greens, mesh, schemes
from bie.capsule import Capsule
from bie.errors import BieError, BlowUp, GeometryError
from bie.membrane import NeoHookean
from bie.quadrature import QuadratureOptions, SingleLayer
from bie.repulsion import Repulsion
from bie.scenes.collide import CollideConfig
from bie.scenes.driver import Output, run
from bie.scenes.migrate import MigrateConfig
from bie.scenes.shear import ShearConfig
from bie.solver import DT_FACTOR
from bie.tables import far_field_velocity
from hmc.tables import collision_curve
from margio.files import source_commit
from margio.tables import FLOPPY, PAIRS, STIFF

from ._common import richardson, scheme_factor
from ._harness import append_rows, write_csv

OUT = Path("results/benchmarks")


# --- speed ---------------------------------------------------------------------------------------

def speed_args(p):
    p.add_argument("--nsub", type=int, default=3)
    p.add_argument("--repeat", type=int, default=50)
    p.add_argument("--order", type=int, default=QuadratureOptions().order)


def speed(a):
    """Speed of one single-layer velocity evaluation (production quadrature).

    Prints the best and median wall time after JIT and the rate of regular-rule
    kernel evaluations (targets × elements × rule points per second), and the time of the
    membrane forces.
    """
    m = mesh.icosphere(a.nsub)
    x = m.x * [1.3, 0.85, 0.9]                    # a deformed capsule
    mem = NeoHookean(m, 5.0)
    f = mem.traction(x)
    for name, g in (("free", greens.free_space()), ("blake h=2", greens.blake(-2.0))):
        sl = SingleLayer(g, QuadratureOptions(order=a.order))
        sl.velocity(x, m.faces, f)                # JIT / cache load
        ts = []
        for _ in range(a.repeat):
            t = time.perf_counter()
            sl.velocity(x, m.faces, f)
            ts.append(time.perf_counter() - t)
        nq = len(sl._w)
        evals = m.n_nodes * m.n_faces * nq * (2 if isinstance(g, greens.BlakeWall) else 1)
        print(f"{name:10s} nsub={a.nsub} nodes={m.n_nodes} order={a.order} "
              f"threads={numba.get_num_threads()}: best {min(ts) * 1e3:.2f} ms, "
              f"median {np.median(ts) * 1e3:.2f} ms, "
              f"{evals / min(ts) / 1e6:.0f} M kernel evaluations/s")
    t = time.perf_counter()
    for _ in range(a.repeat):
        mem.forces(x)
    print(f"membrane forces nsub={a.nsub}: {(time.perf_counter() - t) / a.repeat * 1e3:.3f} ms")


# --- shear-convergence ---------------------------------------------------------------------------

def shear_convergence_args(p):
    p.add_argument("--ca", type=float, nargs="+", default=[0.2, 0.5])
    p.add_argument("--nsub", type=int, nargs="+", default=[1, 2, 3, 4])
    p.add_argument("--strain", type=float, default=10.0)
    p.add_argument("--out", type=Path, default=OUT / "shear_convergence.csv")


def shear_convergence(a):
    """Mesh convergence of the shear scene: D, θ, S_yy at nsub 1–4 with a Richardson estimate.

    Writes ``--out`` (one row per Ca × nsub, plus a row ``nsub = inf`` with the Richardson
    extrapolation from the three finest levels, h ∝ 2^-nsub, and its observed order p).
    """
    rows = []
    for ca in a.ca:
        res = []
        for n in a.nsub:
            s = run(ShearConfig(ca=ca, nsub=n, strain=a.strain))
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


# --- dt-sweep ------------------------------------------------------------------------------------

def stable(ca, nsub, f, strain, d_ref, scheme="rk2"):
    try:
        # one output at the end: the output interval must not cap dt
        s = run(ShearConfig(ca=ca, nsub=nsub, strain=strain, dt_factor=f, every=strain,
                            scheme=scheme))
    except BlowUp:
        return False
    return abs(s["D"] / d_ref - 1) < 0.02


def largest_stable(ca, nsub, strain, lo=DT_FACTOR, hi=16 * DT_FACTOR, iters=6, scheme="rk2"):
    d_ref = run(ShearConfig(ca=ca, nsub=nsub, strain=strain, dt_factor=DT_FACTOR / 4,
                            every=strain, scheme=scheme))["D"]
    if not stable(ca, nsub, lo, strain, d_ref, scheme):
        return None
    while stable(ca, nsub, hi, strain, d_ref, scheme):
        lo, hi = hi, 2 * hi
        if hi > 256 * DT_FACTOR:
            return float("inf")
    for _ in range(iters):
        mid = (lo * hi) ** 0.5
        lo, hi = (mid, hi) if stable(ca, nsub, mid, strain, d_ref, scheme) else (lo, mid)
    return lo


def dt_sweep_args(p):
    p.add_argument("--nsub", type=int, nargs="+", default=[2, 3])
    p.add_argument("--ca", type=float, nargs="+", default=[0.05, 0.2, 0.5, 1.0])
    p.add_argument("--strain", type=float, default=3.0)
    p.add_argument("--scheme", nargs="+", default=["rk2"], choices=sorted(schemes.SCHEMES))
    p.add_argument("--iters", type=int, default=6, help="bisection steps of the factor")
    p.add_argument("--out", type=Path, default=OUT / "dt_sweep.csv")


def dt_sweep(a):
    """Largest stable time step of the explicit membrane dynamics (shear scene).

    For each (scheme, nsub, Ca) the safety factor f of dt = f·min(scale·Ca, 1)·h_min
    (scale: the scheme's :data:`bie.schemes.STEP_SCALE`) is bisected: a run is *stable*
    when it reaches the strain without a blow-up error and its final Taylor D agrees
    with the reference run of the same scheme (f = DT_FACTOR/4) within 2 %.  Prints
    and writes ``--out`` with the largest stable f, the default DT_FACTOR, the margin
    f_max / DT_FACTOR, the largest stable step of the rest sphere ``dt_max`` and
    ``dt_max_per_evaluation`` (over the scheme's stages, the number that decides the cost):
    if the real-axis stability interval is what limits the step, f_max is the same for
    every scheme.
    """
    rows = []
    for scheme in a.scheme:
        for nsub in a.nsub:
            for ca in a.ca:
                fmax = largest_stable(ca, nsub, a.strain, iters=a.iters, scheme=scheme)
                margin = None if fmax is None else fmax / DT_FACTOR
                t = Capsule.sphere(nsub, ca).stable_time(scale=schemes.STEP_SCALE[scheme])
                dt_max = None if fmax is None else fmax * t
                rows.append({"scheme": scheme, "nsub": nsub, "ca": ca, "f_max_stable": fmax,
                             "dt_factor": DT_FACTOR, "margin": margin, "dt_max": dt_max,
                             "dt_max_per_evaluation": None if dt_max is None
                             else dt_max / schemes.STAGES[scheme]})
                print(rows[-1], flush=True)
    write_csv(a.out, rows)


# --- accuracy-vs-cost ----------------------------------------------------------------------------

#: the capillary number of the accuracy sweeps
ACCURACY_CA = 0.2
PRESETS = {"fast": {"nsub": 2, "dt_factor": DT_FACTOR, "order": 2},
           "paper": {"nsub": 3, "dt_factor": DT_FACTOR, "order": 2}}


def _shape(nsub, folder):
    path = folder / f"shape_Ca{ACCURACY_CA}_n{nsub}.vtu"
    if not path.exists():
        run(ShearConfig(ca=ACCURACY_CA, nsub=nsub, strain=10.0), Output(shape=path))
    return path


def evaluate(quantity, nsub, dt_factor, order, folder):
    """(value, wall seconds) of one quantity at one setting."""
    q = QuadratureOptions(order=order)
    shape = None if quantity == "D" else _shape(nsub, folder)   # shape cost not counted
    t = time.perf_counter()
    if quantity == "D":
        v = run(ShearConfig(ca=ACCURACY_CA, nsub=nsub, strain=8.0, dt_factor=dt_factor,
                            quadrature=q))["D"]
    elif quantity == "vm":
        v = run(MigrateConfig(ca=ACCURACY_CA, y0=2.0, nsub=nsub, shape=shape,
                              dt_factor=dt_factor, quadrature=q))["vm"]
    else:
        v = run(CollideConfig(ca=(ACCURACY_CA, ACCURACY_CA), offset=0.5, nsub=nsub,
                              shapes=(shape, shape), dt_factor=dt_factor,
                              quadrature=q))["Delta"][0]
    return v, time.perf_counter() - t


def load_points(csv_path: Path) -> dict:
    """Points of an earlier (possibly interrupted) run: (quantity, nsub, f, order) → (value, wall)."""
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


def accuracy_vs_cost_args(p):
    p.add_argument("--quantities", nargs="+", default=["D", "vm", "Delta"],
                   choices=["D", "vm", "Delta"])
    p.add_argument("--max-nsub", type=int, nargs="+", default=[4, 4, 3],
                   help="finest mesh level per quantity")
    p.add_argument("--out", type=Path, default=OUT / "accuracy_vs_cost.pdf")
    p.add_argument("--fresh", action="store_true",
                   help="ignore the points of an earlier run in the CSV beside --out")


def accuracy_vs_cost(a):
    """Accuracy against run time of the three BI quantities that feed the tables.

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
    count of the run (column ``threads``; set NUMBA_NUM_THREADS).  The workflow's rule
    ``accuracy_vs_cost`` runs it (``snakemake -c2 results/benchmarks/accuracy_vs_cost.pdf``).
    """
    done = {} if a.fresh else load_points(a.out.with_suffix(".csv"))
    folder = a.out.parent / "accuracy_shapes"
    folder.mkdir(parents=True, exist_ok=True)
    rows = []
    for q, mx in zip(a.quantities, a.max_nsub):
        rows += sweep(q, mx, folder, done)
        write_csv(a.out.with_suffix(".csv"), rows, keeps_rows=bool(done))   # keep partial results
    plot(rows, a.out)
    print(f"wrote {a.out} and {a.out.with_suffix('.csv')}")


# --- bending -------------------------------------------------------------------------------------

BENDING_CSV = OUT / "bending.csv"
FIELDS = ["ca", "nsub", "bending", "strain", "D_end", "D_mean", "D_min", "D_max", "D_range_rel",
          "theta_min", "theta_max", "D_err_vs_25_12_Ca", "steps", "dt", "wall_s", "threads",
          "status"]


def done(path):
    if not path.is_file():
        return set()
    with open(path) as fh:
        return {(float(r["ca"]), int(r["nsub"]), float(r["bending"]), float(r["strain"]))
                for r in csv.DictReader(fh)}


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
        s = run(ShearConfig(ca=ca, nsub=nsub, strain=strain, bending=eb, every=0.25),
                Output(checkpoint=ckpt, resume=ckpt is not None and ckpt.is_file(),
                       progress=lambda m: print(m, flush=True)))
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

    tmp = Path(tempfile.mkdtemp(prefix="bending_effect_"))
    rows = []
    base = {}
    for eb in [0.0] + [b for b in bendings if b != 0.0]:
        t0 = time.perf_counter()
        val = {}
        shapes = {}
        for sp, ca in ((STIFF, 0.2), (FLOPPY, 0.5)):
            shapes[sp] = tmp / f"{sp}_{eb:g}.vtu"
            val[f"D_{sp}"] = run(ShearConfig(ca=ca, nsub=nsub, strain=10.0, bending=eb),
                                 Output(shape=shapes[sp]))["D"]
            val[f"vm_{sp}"] = run(MigrateConfig(ca=ca, y0=2.0, nsub=nsub, shape=shapes[sp],
                                                bending=eb))["vm"]
        val["Delta_ss"] = run(CollideConfig(ca=(0.2, 0.2), offset=0.5, nsub=nsub,
                                            shapes=(shapes[STIFF], shapes[STIFF]),
                                            bending=eb))["Delta"][0]
        sf = run(CollideConfig(ca=(0.2, 0.5), offset=0.5, nsub=nsub,
                               shapes=(shapes[STIFF], shapes[FLOPPY]), bending=eb))
        val["Delta_sf"], val["Delta_fs"] = sf["Delta"]
        if eb == 0.0:
            base = val
        row = {"bending": eb, "nsub": nsub, "wall_s": round(time.perf_counter() - t0, 1)}
        for k, v in val.items():
            row[k] = v
            row[f"{k}_rel"] = v / base[k] - 1.0
        rows.append(row)
        print(row, flush=True)
    write_csv(out, rows)


def bending_args(p):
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


def bending(a):
    """Low-Ca capsules in shear with and without bending rigidity: is the steady shape steady?

    A neo-Hookean membrane without bending rigidity buckles under the compressive
    tensions of low-Ca shear (Lac et al. 2004); a fine mesh resolves the wrinkles and
    D drifts.  For each (Ca, nsub, E_b) one shear run to ``--strain``; a row records
    D at the end, the range of D and θ over strain ≥ ``--settle`` (the shape has
    settled long before: the relaxation time is ~Ca), the relative error of the
    mean D against the small-deformation limit (25/12) Ca (Barthès-Biesel &
    Rallison 1981), the steps and the wall time, or the blow-up message.  Rows are appended
    to ``--out`` (default ``results/benchmarks/bending.csv``) as each run ends (a rerun
    skips rows already there), so a killed sweep keeps what it finished.  ``--checkpoints
    DIR``: each run keeps its solver state there (every strain unit, and at Ctrl-C or
    SIGTERM); a rerun continues a run whose checkpoint is there (``wall_s`` is then the sum
    over the sessions).

    ``--effect``: what E_b does at the paper's Ca (0.2 stiff, 0.5 floppy): D (shear, strain
    10), v_m (migrate at y0 = 2 from that shape) and Δ (collide δ = 0.5, ss and sf, from the
    shapes), each against E_b = 0 on the same mesh (nsub 2 unless ``--nsub`` names another);
    rows in ``results/benchmarks/bending_effect.csv``.
    """
    numba.set_num_threads(a.threads)
    if a.effect:
        effect(a.bending, a.nsub[0] if a.nsub != [3] else 2,
               a.out or BENDING_CSV.with_name("bending_effect.csv"))
        return
    a.out = a.out or BENDING_CSV
    have = done(a.out)
    for ca in a.ca:
        for nsub in a.nsub:
            for eb in a.bending:
                if (ca, nsub, eb, a.strain) in have:
                    print(f"skip Ca {ca} nsub {nsub} E_b {eb} strain {a.strain}: in {a.out}")
                    continue
                row = one(ca, nsub, eb, a.strain, a.settle, a.threads, a.checkpoints)
                append_rows(a.out, [row], FIELDS)
                print({k: row.get(k) for k in FIELDS}, flush=True)


# --- the migrate and collide scenes: migration, collision, timing, resolution, rigid -------------

CA = {STIFF: 0.2, FLOPPY: 0.5}


def shape(ca, nsub, folder=None):
    path = (folder or OUT / "shapes") / f"Ca{ca}_n{nsub}.vtu"
    if not path.exists():
        s = run(ShearConfig(ca=ca, nsub=nsub, strain=10.0), Output(shape=path))
        (path.with_suffix(".syy")).write_text(repr(s["stresslet"][1][1]))
    return path, float(path.with_suffix(".syy").read_text())


def write(name, rows):
    write_csv(OUT / name, rows)


def migration(a=None):
    """v_m(y0) of the migrate scene, its far-field ratio, nsub 2 against 3 →
    ``migration_points.csv``."""
    rows = []
    for sp, ca in CA.items():
        for nsub, heights in ((2, (1.5, 2.0, 3.0, 4.0, 5.0)), (3, (2.0,))):
            path, syy = shape(ca, nsub)
            for y0 in heights:
                r = run(MigrateConfig(ca=ca, y0=y0, nsub=nsub, shape=path))
                far = float(far_field_velocity(y0, syy))
                row = {"species": sp, "ca": ca, "nsub": nsub, "y0": y0, "vm": r["vm"],
                       "vm_spread": r["vm_spread"], "far_field": far, "ratio": r["vm"] / far,
                       "strain": r["strain"], "converged": r["converged"], "wall_s": r["wall_s"]}
                rows.append(row)
                print(row, flush=True)
    write("migration_points.csv", rows)


def _pair(a, b, delta, nsub, **kw):
    pa, _ = shape(CA[a], nsub)
    pb, _ = shape(CA[b], nsub)
    return run(CollideConfig(ca=(CA[a], CA[b]), offset=delta, nsub=nsub, shapes=(pa, pb), **kw))


def collision(a=None):
    """Δ^{ss,ff,sf,fs} at δ = 0.25..1, nsub 2 against 3 → ``collision_points.csv``."""
    rows = []
    for nsub, offsets in ((2, (0.25, 0.5, 0.75, 1.0)), (3, (0.5,))):
        for d in offsets:
            ss = _pair(STIFF, STIFF, d, nsub)
            ff = _pair(FLOPPY, FLOPPY, d, nsub)
            sf = _pair(STIFF, FLOPPY, d, nsub)
            row = {"nsub": nsub, "delta": d, "ss": ss["Delta"][0], "ff": ff["Delta"][0],
                   "sf": sf["Delta"][0], "fs": sf["Delta"][1],
                   "order_fs<ff<ss<sf": sf["Delta"][1] < ff["Delta"][0] < ss["Delta"][0] < sf["Delta"][0],
                   "min_gap_ss": ss["min_gap"], "min_gap_sf": sf["min_gap"],
                   "wall_s": ss["wall_s"] + ff["wall_s"] + sf["wall_s"]}
            rows.append(row)
            print(row, flush=True)
    write("collision_points.csv", rows)


def timing(a=None):
    """One migration point and one homogeneous collision, symmetric and full →
    ``scene_timing.csv``."""
    rows = []
    path, _ = shape(0.2, 2)
    run(MigrateConfig(ca=0.2, y0=2.0, nsub=2, shape=path, max_strain=6.0))     # JIT warm-up
    t = time.perf_counter()
    r = run(MigrateConfig(ca=0.2, y0=2.0, nsub=2, shape=path))
    rows.append({"case": "migrate Ca0.2 y0=2 nsub2", "wall_s": time.perf_counter() - t,
                 "strain": r["strain"], "steps": r["steps"]})
    for sym in (True, False):
        t = time.perf_counter()
        r = run(CollideConfig(ca=(0.2, 0.2), offset=0.5, nsub=2, shapes=(path, path),
                              symmetric=sym))
        rows.append({"case": f"collide ss delta=0.5 nsub2 {'symmetric' if sym else 'full'}",
                     "wall_s": time.perf_counter() - t, "strain": r["strain"], "steps": r["steps"]})
    for row in rows:
        print(row)
    print(f"symmetric speed-up: {rows[2]['wall_s'] / rows[1]['wall_s']:.2f}x")
    write("scene_timing.csv", rows)


def rigid(nsub=2, deltas=(1.0, 2.0), ca=0.005, bending=0.0, quadrature=None, out=None,
          dt_factor=None, checkpoints=None):
    """A nearly rigid symmetric pair (x0 = x_end = 3): Δ, closest approach, contact deformation.

    Rows are appended to ``out`` (default rigid_pair_n<nsub>.csv) as each run ends, and
    a rerun skips the (Ca, δ, nsub, E_b, quadrature) rows already there.  Recorded:
    Δ, the smallest node gap (film thickness, an upper bound on the surface gap) and the
    strain at which it occurs, Taylor D before contact (strain 1) and its maximum during
    the collision (the flattening), steps, wall time.  ``checkpoints``: a folder for each
    run's solver state (every strain unit); a run whose checkpoint is there continues from
    it (an nsub-4 pass takes hours), and its wall time is then the sum over the sessions.
    """
    q = quadrature or QuadratureOptions()
    path = OUT / (out or f"rigid_pair_n{nsub}.csv")
    dt_factor = dt_factor or DT_FACTOR
    key = lambda r: (float(r["ca"]), float(r["delta"]), int(r["nsub"]), float(r["bending"]),  # noqa: E731
                     int(r["order"]), float(r["near"]), int(r["max_level"]),
                     float(r.get("dt_factor") or DT_FACTOR))
    have = set()
    if path.is_file():
        with open(path) as fh:
            have = {key(r) for r in csv.DictReader(fh)}
    for delta in deltas:
        row = {"ca": ca, "delta": delta, "nsub": nsub, "bending": bending, "order": q.order,
               "near": q.near, "max_level": q.max_level, "dt_factor": dt_factor,
               "commit": source_commit()}
        if key(row) in have:
            print(f"skip {row}: in {path}")
            continue
        seen = {"gap": np.inf}

        def progress(m):
            # the gap of the last progress line: what a run that fails in contact reached
            if "gap=" in m:
                seen["gap"] = min(seen["gap"], float(m.split("gap=")[1].split()[0]))
            print(m, flush=True)

        t0 = time.perf_counter()
        ckpt = None
        if checkpoints is not None:
            ckpt = Path(checkpoints) / (f"ca{ca:g}_d{delta:g}_n{nsub}_eb{bending:g}_o{q.order}"
                                        f"_near{q.near:g}_l{q.max_level}_f{dt_factor:g}.npz")
            if ckpt.is_file():
                print(f"continuing from {ckpt}", flush=True)
        try:
            r = run(CollideConfig(ca=(ca, ca), offset=delta, nsub=nsub, x0=3.0, x_end=3.0,
                                  quadrature=q, bending=bending, dt_factor=dt_factor),
                    Output(checkpoint=ckpt, resume=ckpt is not None and ckpt.is_file(),
                           progress=progress))
        except GeometryError as e:     # a contact the mesh cannot hold: a row, not a crash
            row.update(Delta="", min_gap=seen["gap"], failure=str(e),
                       wall_s=round(time.perf_counter() - t0, 1))
        else:
            tr = r["trajectory"]
            t, gap, d1 = (np.asarray(tr[k]) for k in ("strain", "gap", "D1"))
            k = int(np.argmin(gap))
            row.update(Delta=r["Delta"][0], min_gap=r["min_gap"], strain_at_min_gap=float(t[k]),
                       D_before=float(d1[np.searchsorted(t, 1.0)]), D_max=float(d1.max()),
                       D_at_min_gap=float(d1[k]), steps=r["steps"], wall_s=round(r["wall_s"], 1),
                       failure="")
        print(row, flush=True)
        old = []
        if path.is_file():
            with open(path) as fh:
                old = list(csv.DictReader(fh))
        fields = list(dict.fromkeys([k for r in old for k in r] + list(row)))
        write_csv(path, [{k: r.get(k, "") for k in fields} for r in old + [row]], fields,
                  keeps_rows=True)


def resolution(pairs=PAIRS[:3], coarse=(0.25, 0.5, 1.0, 1.5, 2.0, 2.5),
               probes=(0.125, 0.375, 0.75, 1.25), nsub=2, coarse_runs=None):
    """Linear interpolation of the coarse δ grid (the fast preset's) against runs at probe δ.

    The interpolant is hmc's (:func:`hmc.tables.collision_curve`: linear below the
    first offset down to δ = 0), so the check is of the model the sampler sees.
    ``coarse_runs``: a workflow's results/bie/collide folder to take the coarse
    runs from (pair/d<δ>.json) instead of recomputing them.  Rows in
    ``collision_resolution.csv``.
    """
    import json

    rows = []
    for p in pairs:
        vals = {}
        for d in sorted(set(coarse) | set(probes)):
            f = Path(coarse_runs or "/nonexistent") / p / f"d{d:g}.json"
            vals[d] = (json.loads(f.read_text())["Delta"] if f.exists()
                       else _pair(p[0], p[1], d, nsub)["Delta"])
        for k, name in ((0, p), (1, p[::-1])):
            if k == 1 and p[0] == p[1]:
                continue
            vc = np.array([vals[d][k] for d in coarse])
            for d in probes:
                interp = float(collision_curve(np.array(coarse, float), vc, 2.5)(d))
                rows.append({"pair": name, "delta": d, "computed": vals[d][k], "interp": interp,
                             "diff": abs(vals[d][k] - interp)})
                print(rows[-1], flush=True)
    write("collision_resolution.csv", rows)


def rigid_levels(path=Path("data/benchmarks/rigid_pair.csv"), bending=1e-4, delta=1.0) -> dict:
    """The nearly rigid pair's passes that finished with the default quadrature and dt factor,
    as {(Ca, nsub): CSV row}; two rows for one (Ca, nsub) are refused."""
    q = QuadratureOptions()
    levels = {}
    with open(path) as fh:
        for r in csv.DictReader(fh):
            if (float(r["bending"]) != bending or float(r["delta"]) != delta or r["failure"]
                    or int(r["order"]) != q.order or float(r["near"]) != q.near
                    or int(r["max_level"]) != q.max_level
                    or float(r["dt_factor"] or DT_FACTOR) != DT_FACTOR):
                continue
            key = (float(r["ca"]), int(r["nsub"]))
            if key in levels:
                raise ValueError(f"{path}: two rows for Ca {key[0]:g} at nsub {key[1]}")
            levels[key] = r
    return levels


def rigid_summary(path=Path("data/benchmarks/rigid_pair.csv"), bending=1e-4, delta=1.0, figure=True):
    """The mesh convergence of the nearly rigid pair, per Ca, from its stored rows.

    For each Ca with passes at nsub 2, 3 and 4 (default quadrature, dt factor 0.5, no
    failure): Δ and the smallest node gap at each level, the observed order p and the
    Richardson limit (:func:`_common.richardson`: the edge halves with each level), and
    over the converged Ca the power law Δ∞ ∝ Ca^q (least squares in log-log).  Ca with
    fewer levels are listed with their levels only.  Writes rigid_pair_summary.csv and
    (``figure``) rigid_pair_convergence.png under the output folder; returns the rows.
    """
    levels = {k: (float(r["Delta"]), float(r["min_gap"]))
              for k, r in rigid_levels(path, bending, delta).items()}
    out = []
    for ca in sorted({c for c, _ in levels}, reverse=True):
        have = sorted(n for c, n in levels if c == ca)
        row = {"ca": ca, "levels": " ".join(map(str, have))}
        for n in (2, 3, 4):
            row[f"Delta_n{n}"], row[f"gap_n{n}"] = levels.get((ca, n), (float("nan"),) * 2)
        if {2, 3, 4} <= set(have):
            dl, p, err = richardson([row[f"Delta_n{n}"] for n in (2, 3, 4)])
            gl, pg, _ = richardson([row[f"gap_n{n}"] for n in (2, 3, 4)])
            row.update(Delta_limit=dl, order=p, Delta_error=err, gap_limit=gl, gap_order=pg)
        else:
            row.update(Delta_limit=float("nan"), order=float("nan"), Delta_error=float("nan"),
                       gap_limit=float("nan"), gap_order=float("nan"))
        out.append(row)
        print(", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in row.items()))
    conv = [r for r in out if np.isfinite(r["Delta_limit"])]
    if len(conv) >= 2:
        slope = np.polyfit(np.log([r["ca"] for r in conv]), np.log([r["Delta_limit"] for r in conv]), 1)[0]
        gslope = np.polyfit(np.log([r["ca"] for r in conv]), np.log([r["gap_limit"] for r in conv]), 1)[0]
        print(f"converged Ca {[r['ca'] for r in conv]}: Delta_limit ~ Ca^{slope:.3f}, "
              f"gap_limit ~ Ca^{gslope:.3f}")
    write("rigid_pair_summary.csv", out)
    if figure:
        _rigid_figure(out, OUT / "rigid_pair_convergence.png")
    return out


def _rigid_figure(rows, png):
    """Δ and the film against the edge length squared (per Ca), and the limits against Ca."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(12, 3.6), constrained_layout=True)
    h2 = {n: 4.0 ** (2 - n) for n in (2, 3, 4)}          # (edge / edge at nsub 2)^2
    for r in rows:
        for a, key in ((ax[0], "Delta"), (ax[1], "gap")):
            x = [h2[n] for n in (2, 3, 4) if np.isfinite(r[f"{key}_n{n}"])]
            y = [r[f"{key}_n{n}"] for n in (2, 3, 4) if np.isfinite(r[f"{key}_n{n}"])]
            line, = a.plot(x, y, "o-", label=f"Ca {r['ca']:g}")
            if np.isfinite(r[f"{key}_limit"]):
                a.plot([0.0], [r[f"{key}_limit"]], "*", ms=10, color=line.get_color())
    ax[0].set(xlabel="(edge / edge at nsub 2)²", ylabel="Δ(δ = 1) / a",
              title="Δ against the mesh (★ Richardson)")
    ax[1].set(xlabel="(edge / edge at nsub 2)²", ylabel="min node gap / a", title="the film")
    ax[0].legend(fontsize=8)
    conv = [r for r in rows if np.isfinite(r["Delta_limit"])]
    ca = [r["ca"] for r in rows]
    ax[2].loglog(ca, [r["Delta_n3"] for r in rows], "s--", mfc="none", label="Δ nsub 3")
    ax[2].loglog(ca, [r["gap_n3"] for r in rows], "^--", mfc="none", label="gap nsub 3")
    if conv:
        ax[2].loglog([r["ca"] for r in conv], [r["Delta_limit"] for r in conv], "*-", ms=10, label="Δ limit")
        ax[2].loglog([r["ca"] for r in conv], [r["gap_limit"] for r in conv], "*-", ms=10, label="gap limit")
    ax[2].set(xlabel="Ca", ylabel="/ a", title="against Ca")
    ax[2].legend(fontsize=8)
    fig.savefig(png, dpi=120)
    plt.close(fig)
    print(f"wrote {png}")


def _out_dir(p):
    p.add_argument("--out-dir", type=Path, default=OUT,
                   help="folder of the CSVs (and of the shapes the scenes start from)")


def _scenes(func):
    """A scene command: its output folder from ``--out-dir``."""
    def command(a):
        global OUT
        OUT = a.out_dir
        return func(a)
    command.__doc__ = func.__doc__
    return command


def resolution_args(p):
    _out_dir(p)
    p.add_argument("--coarse-runs", default=None, help="reuse a workflow's collide runs")
    p.add_argument("--coarse", type=float, nargs="+", default=None, help="the table's offsets")
    p.add_argument("--probes", type=float, nargs="+", default=None, help="offsets to check")


def resolution_command(a):
    kw = {k: tuple(v) for k, v in (("coarse", a.coarse), ("probes", a.probes)) if v}
    resolution(coarse_runs=a.coarse_runs, **kw)


resolution_command.__doc__ = resolution.__doc__


def rigid_args(p):
    _out_dir(p)
    p.add_argument("--nsub", type=int, default=2, help="mesh level")
    p.add_argument("--deltas", type=float, nargs="+", default=[1.0, 2.0], help="offsets")
    p.add_argument("--ca", type=float, nargs="+", default=[0.005], help="capillary numbers")
    p.add_argument("--bending", type=float, default=0.0, help="E_b")
    p.add_argument("--order", type=int, default=2, help="Dunavant degree")
    p.add_argument("--near", type=float, default=2.0, help="nearly-singular threshold")
    p.add_argument("--max-level", type=int, default=4, help="subdivision levels")
    p.add_argument("--out", default=None, help="CSV name under --out-dir")
    p.add_argument("--dt-factor", type=float, default=None, help="automatic-dt factor")
    p.add_argument("--checkpoints", type=Path, default=None,
                   help="folder of the runs' checkpoints (a rerun continues them)")


def rigid_command(a):
    q = QuadratureOptions(order=a.order, near=a.near, max_level=a.max_level)
    for ca in a.ca:
        rigid(a.nsub, a.deltas, ca, a.bending, q, a.out, a.dt_factor, a.checkpoints)


rigid_command.__doc__ = rigid.__doc__


def rigid_summary_args(p):
    _out_dir(p)
    p.add_argument("--rows", type=Path, default=Path("data/benchmarks/rigid_pair.csv"),
                   help="the pair's passes (a CSV of `bie rigid`)")
    p.add_argument("--bending", type=float, default=1e-4, help="E_b of the passes summarised")
    p.add_argument("--no-figure", action="store_true", help="the CSV only")


def rigid_summary_command(a):
    try:
        rigid_summary(a.rows, bending=a.bending, figure=not a.no_figure)
    except ValueError as e:
        raise SystemExit(f"rigid-summary: {e}") from None


rigid_summary_command.__doc__ = rigid_summary.__doc__


# --- collide-dt ----------------------------------------------------------------------------------

def pair(text):
    """CA1:CA2:δ."""
    try:
        ca1, ca2, d = (float(v) for v in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"pair {text!r}: expected CA1:CA2:OFFSET") from None
    return ca1, ca2, d


def collide_dt_args(p):
    p.add_argument("--pairs", nargs="+", type=pair, default=[(0.2, 0.2, 0.25), (0.2, 0.5, 0.125)])
    p.add_argument("--variants", nargs="+", type=scheme_factor,
                   default=[("rk2", 0.25), ("rk2", 1.0), ("rk2", 1.5), ("rk2", 2.0),
                            ("rkc3", 0.75), ("rkc4", 0.75), ("rkc4", 1.0)])
    p.add_argument("--nsub", type=int, default=2)
    p.add_argument("--out", type=Path, default=OUT / "collide_dt.csv")


def collide_dt(a):
    """Time step against the error of a pair collision: Δ by scheme and dt factor.

    A suspension's trajectories are chaotic, so the difference of two time steps there grows
    with strain whatever its size (``suspension dt``).  A pair collision in free space is
    not: its cross-stream displacements Δ (the HMC model's input, :mod:`hmc.tables`) converge
    with the step.  For each pair CA1:CA2:δ (spheres at the start, as the table rule) each
    SCHEME:FACTOR variant runs the collide scene (:class:`bie.scenes.collide.CollideConfig`)
    with output only every 1 strain (so the output cadence does not cap the step); reported:
    steps, evaluations of the velocity (steps × stages), wall time, Δ₁ and Δ₂ and their
    relative errors against the first variant (the reference: make it the shortest step).
    """
    commit, rows = source_commit(), []
    for ca1, ca2, d in a.pairs:
        ref = None
        for scheme, f in a.variants:
            t = time.perf_counter()
            s = run(CollideConfig(ca=(ca1, ca2), offset=d, nsub=a.nsub, dt_factor=f,
                                  scheme=scheme, every=1.0))
            wall = time.perf_counter() - t
            delta = s["Delta"]
            ref = ref or delta
            rows.append({"ca1": ca1, "ca2": ca2, "offset": d, "nsub": a.nsub, "scheme": scheme,
                         "dt_factor": f, "steps": s["steps"],
                         "evaluations": s["steps"] * schemes.STAGES[scheme], "wall_s": wall,
                         "delta1": delta[0], "delta2": delta[1],
                         "rel_err1": abs(delta[0] / ref[0] - 1), "rel_err2": abs(delta[1] / ref[1] - 1),
                         "commit": commit})
            print({k: (f"{v:.4g}" if isinstance(v, float) else v) for k, v in rows[-1].items()},
                  flush=True)
    write_csv(a.out, rows)


# --- repulsion -----------------------------------------------------------------------------------

def repulsion_args(p):
    p.add_argument("--nsub", type=int, default=2)
    p.add_argument("--strength", type=float, default=1.0)
    p.add_argument("--gap", type=float, default=0.1)
    p.add_argument("--out", type=Path, default=OUT / "repulsion_effect.csv")


def repulsion(a):
    """Effect of the short-range repulsion where it can be checked.

    Homogeneous stiff pair collisions (Ca 0.2) at δ = 0.125 and 0.25 and one stiff capsule
    held at y0 = 1.25 above a wall, each with and without the repulsion
    (bie.repulsion.Repulsion); sphere starts.  Writes ``--out``: Δ or v_m both ways, the
    relative change, the closest gap and the number of node pairs/walls in range.
    """
    rows = []
    for delta in (0.125, 0.25):
        res = {}
        for name, rep in (("off", None), ("on", Repulsion(a.gap, a.strength))):
            s = run(CollideConfig(ca=(0.2, 0.2), offset=delta, nsub=a.nsub, repulsion=rep))
            res[name] = s
            print(f"collide δ={delta} repulsion {name}: Δ={s['Delta'][0]:.6f} "
                  f"min gap {s['min_gap']:.4f} events {s['repulsion_events']}", flush=True)
        rows.append({"case": f"collide ss delta {delta}", "off": res["off"]["Delta"][0],
                     "on": res["on"]["Delta"][0],
                     "change": res["on"]["Delta"][0] / res["off"]["Delta"][0] - 1,
                     "min_gap_off": res["off"]["min_gap"], "min_gap_on": res["on"]["min_gap"],
                     "events": res["on"]["repulsion_events"]})
    res = {}
    for name, rep in (("off", None), ("on", Repulsion(a.gap, a.strength, walls=(0.0,)))):
        s = run(MigrateConfig(ca=0.2, y0=1.25, nsub=a.nsub, repulsion=rep))
        res[name] = s
        print(f"migrate y0=1.25 repulsion {name}: v={s['vm']:.6f} min wall gap "
              f"{s['min_wall_gap']:.4f} events {s['repulsion_events']}", flush=True)
    rows.append({"case": "migrate y0 1.25 (one wall)", "off": res["off"]["vm"],
                 "on": res["on"]["vm"], "change": res["on"]["vm"] / res["off"]["vm"] - 1,
                 "min_gap_off": res["off"]["min_wall_gap"], "min_gap_on": res["on"]["min_wall_gap"],
                 "events": res["on"]["repulsion_events"]})
    for r in rows:
        r.update(nsub=a.nsub, strength=a.strength, gap=a.gap)
    write_csv(a.out, rows)


#: name → (arguments, command, one line of help)
COMMANDS = {
    "speed": (speed_args, speed, "one single-layer velocity evaluation and the membrane forces (prints)"),
    "shear-convergence": (shear_convergence_args, shear_convergence,
                          "D, θ, S_yy of the shear scene at nsub 1–4 and their Richardson limit"),
    "dt-sweep": (dt_sweep_args, dt_sweep, "largest stable dt factor by scheme, mesh and Ca"),
    "accuracy-vs-cost": (accuracy_vs_cost_args, accuracy_vs_cost,
                         "error of D, v_m, Δ against wall time (mesh, dt, quadrature); + PDF"),
    "bending": (bending_args, bending, "low-Ca shear with and without bending (--effect: at Ca 0.2/0.5)"),
    "migration": (_out_dir, _scenes(migration), "v_m(y0) of the migrate scene, far field, nsub 2 vs 3"),
    "collision": (_out_dir, _scenes(collision), "Δ of the four pairs at δ 0.25–1, nsub 2 vs 3"),
    "timing": (_out_dir, _scenes(timing), "one migration point, one collision symmetric and full"),
    "resolution": (resolution_args, _scenes(resolution_command),
                   "the table's δ grid, linearly interpolated, against runs between its offsets"),
    "rigid": (rigid_args, _scenes(rigid_command), "the nearly rigid pair: Δ, film, contact deformation"),
    "rigid-summary": (rigid_summary_args, _scenes(rigid_summary_command),
                      "the rigid pair's mesh convergence per Ca, its Ca power law, figure"),
    "collide-dt": (collide_dt_args, collide_dt, "a pair collision's Δ by scheme and dt factor"),
    "repulsion": (repulsion_args, repulsion, "Δ and v_m with and without the short-range repulsion"),
}
