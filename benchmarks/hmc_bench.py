"""The margination model (hmc): the sampler's and the master equation's speed, accuracy, agreement.

    python -m benchmarks hmc NAME [options]      (python -m benchmarks hmc NAME --help)

* ``speed``: candidate pairs per second, the cost of an X_f point at an error target, the
  master solve (``--chunks``: the cost of running the kernel in chunks);
* ``accuracy-vs-cost``: the sampler's statistical and the master equation's grid error of d̂
  against wall time (+ PDF);
* ``agreement``: raw fixed-N_p HMC against the master equation (z-scores, prints);
* ``master-stability``: the master equation's stability, symmetry breaking, positivity, grid
  error and their cost;
* ``transient-fit``: the master equation in time against B suspension runs' d̂_α(t), over a
  grid of (n0, ξ);
* ``sensitivity``: each model input scaled by 1 ± ε and ξ recalibrated: how far an input would
  have to move to give the paper's ξ.

Without ``--tables`` the synthetic tables of the tests (:mod:`hmc.synthetic`) are used.
"""
from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

from hmc import _kernels as K
from hmc import calibrate as cal
from hmc import master, sampler
from hmc import suspension_runs as sruns
from margio import runfolder
from hmc import synthetic as syn
from hmc import tables as tb
from hmc.model import present_species, suspension
from hmc.synthetic import dense_tables
from margio.tables import FLOPPY, SPECIES, STIFF, slit_width

from ._common import add_hmc_arguments, hmc_tables
from ._harness import write_csv

OUT = Path("results/benchmarks")


# --- speed ---------------------------------------------------------------------------------------

def cand_rate(model, n0, strain=3e5):
    sampler.replica(model, n0, 100, 2e3, 0, obs_every=10.0)  # compile / load cache
    t, cpu = time.perf_counter(), time.process_time()
    raw = sampler.replica(model, n0, 100, strain, 1, obs_every=10.0)
    dt, dcpu = time.perf_counter() - t, time.process_time() - cpu
    c = raw["counts"]
    return c[K.C_CANDIDATES] / dt, c, dt, c[K.C_CANDIDATES] / dcpu


def point(model, n0, threads, target, strain=4e4, max_iter=6):
    """Grow the strain until d-hat err <= target for all species (reliable errors)."""
    for _ in range(max_iter):
        cpu = time.process_time()
        r = sampler.run(model, n0, 100, strain=strain, seed=1, replicas=threads, threads=threads, obs_every=5.0)
        r["cpu_time_s"] = time.process_time() - cpu
        worst = max(r["dhat_err"].values())
        if worst <= target and r["error_reliable"]:
            return r, strain
        grow = max((worst / target) ** 2 * 1.3, 1.5) if worst > target else 2.0
        strain *= grow
    return r, strain


def chunk_cost(model, n0, repeat, strain=2e6, obs_every=10.0):
    """Wall time of a chunked replica and of the one-call kernel for the same run, alternated."""
    import numpy as np

    sampler.replica(model, n0, 100, 2e3, 0, obs_every=obs_every)  # compile / load cache
    chunked, whole = [], []
    for _ in range(repeat):
        t = time.perf_counter()
        raw = sampler.replica(model, n0, 100, strain, 1, obs_every=obs_every)
        chunked.append(time.perf_counter() - t)
        # the same replica in one kernel call: the start replica() draws, then K.simulate
        ss = np.random.SeedSequence(1)
        k_seed = np.uint64(ss.generate_state(1, dtype=np.uint64)[0])
        rng = np.random.default_rng(ss)
        nums = sampler.species_numbers(model.xf, 100, model.species)
        sp = np.concatenate([np.full(nums[a], q, dtype=np.int64) for q, a in enumerate(model.species)])
        rng.shuffle(sp)
        y = rng.uniform(1.0, model.H - 1.0, 100)
        n_obs = int(round(strain / obs_every))
        t = time.perf_counter()
        dsum, *_ = K.simulate(y, sp, *sampler.pack_model(model), model.H, 100 / (n0 * model.H),
                              n_obs, obs_every, sampler.DEFAULT_BINS, max(1, n_obs // 400), k_seed, True, True, 0)
        whole.append(time.perf_counter() - t)
        assert np.array_equal(raw["y"], y), "the chunked run differs from the one-call run"
    return np.median(chunked), np.median(whole), n_obs


def per_chunk_cost(model, n0, chunks=4000, strain=4e5, obs_every=10.0, repeat=3):
    """Seconds one return to Python costs: the same run in ``chunks`` kernel calls against one
    (bit-equal), medians of ``repeat``; a run cut every ``CHUNK_SECONDS`` pays this share."""
    import numpy as np

    n_obs = int(round(strain / obs_every))

    def timed(n_chunks):
        rng = np.random.default_rng(3)
        y = rng.uniform(1.0, model.H - 1.0, 100)
        sp = rng.permutation(np.arange(100) % 2).astype(np.int64)
        sim = K.Simulation(y, sp, *sampler.pack_model(model), model.H, 100 / (n0 * model.H), n_obs,
                           obs_every, sampler.DEFAULT_BINS, max(1, n_obs // 400), np.uint64(7), True, True, 0)
        stops = np.linspace(0, n_obs, n_chunks + 1).round().astype(int)[1:]
        t = time.perf_counter()
        for stop in stops:
            sim.advance(int(stop))
        return time.perf_counter() - t, sim.y.copy()

    timed(2)  # compile / load cache
    many, one = [], []
    for _ in range(repeat):
        dt, y_many = timed(chunks)
        many.append(dt)
        dt, y_one = timed(1)
        one.append(dt)
        assert np.array_equal(y_many, y_one), "the chunked run differs from the one-call run"
    m, o = np.median(many), np.median(one)
    return (m - o) / (chunks - 1), m, o


def speed_args(p):
    add_hmc_arguments(p)
    p.add_argument("--target", type=float, default=0.005)
    p.add_argument("--chunks", action="store_true", help="only the cost of the chunked kernel")
    p.add_argument("--repeat", type=int, default=5)


def speed(a):
    """Speed of the HMC sampler and of the master-equation solver (prints figures).

    Without --tables it writes and uses the synthetic tables of the tests
    (v_m = A (1/y^2 - 1/(H-y)^2), smooth Delta).  Figures printed:

    1. candidate pairs per second on one core (X_f = 0.5, N_p = 100, n0 = 0.026);
    2. the X_f = 0.5 point at N_p = 100 with d-hat error <= target for both species on
       ``--threads`` threads (replicas = threads), and the same for X_f = 0.01, 0.99;
       the strain is grown until the error target is met with a reliable
       (>= 40 tau_int) batch-means window;
    3. master-equation steady state at the default grid and the Richardson pair.

    ``--chunks`` prints only the cost of running the kernel in chunks (what lets Ctrl-C stop a
    run, ``hmc.sampler.CHUNK_SECONDS``): one replica through ``sampler.replica`` against one
    ``K.simulate`` call of the same run (bit-equal), alternated ``--repeat`` times, on one core;
    and the cost of one return to Python, from the same run cut into 4000 kernel calls against
    one (a difference far above the timing noise of a whole run).
    """
    folder, T = hmc_tables(a)
    print(f"tables: {folder}  n0={a.n0} xi={a.xi}")
    if a.chunks:
        print(f"load average at start: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
        ch, wh, n_obs = chunk_cost(suspension(T, 0.5, a.xi, "A"), a.n0, a.repeat)
        print(f"[chunks] X_f=0.5, N_p=100, 2e6 strain ({n_obs} observations): chunked replica {ch:.3f} s, "
              f"one kernel call {wh:.3f} s (medians of {a.repeat}); cost of the chunks {100 * (ch / wh - 1):+.2f} %")
        per, many, one = per_chunk_cost(suspension(T, 0.5, a.xi, "A"), a.n0)
        print(f"[chunk return] 4000 kernel calls {many:.3f} s against one {one:.3f} s: {per * 1e6:.1f} us a return; "
              f"at one return every CHUNK_SECONDS = {sampler.CHUNK_SECONDS:g} s: "
              f"{100 * per / sampler.CHUNK_SECONDS:.3f} %")
        return

    m = suspension(T, 0.5, a.xi, "A")
    print(f"load average at start: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    rate, c, dt, rate_cpu = cand_rate(m, a.n0)
    print(f"[1] candidates/s (1 core, X_f=0.5, N_p=100): {rate / 1e6:.1f} M/s wall, {rate_cpu / 1e6:.1f} M/s CPU time "
          f"({c[K.C_CANDIDATES]} candidates in {dt:.2f} s; accepted {c[K.C_ACCEPTED] / c[K.C_CANDIDATES]:.3f}, "
          f"decided without moving {c[K.C_QUICK_REJECT] / c[K.C_CANDIDATES]:.3f})")

    for xf in (0.5, 0.01, 0.99):
        m = suspension(T, xf, a.xi, "A")
        r, strain = point(m, a.n0, a.threads, a.target)
        errs = ", ".join(f"{s}: {r['dhat'][s]:.4f} +- {r['dhat_err'][s]:.4f}" for s in m.species)
        print(f"[2] X_f={xf}: N_p=100, {a.threads} replicas x strain {strain:.3g} on {a.threads} threads: "
              f"{r['wall_time_s']:.2f} s wall / {r['cpu_time_s']:.2f} s CPU (final run), d-hat {errs}, tau_int {max(r['tau_int_strain']):.0f}, "
              f"reliable={r['error_reliable']}, candidates {r['candidates']:.3g}")

    m = suspension(T, 0.5, a.xi, "A")
    master.solve(m, a.n0, 32)  # compile / load cache
    for cells in (master.DEFAULT_CELLS // 2, master.DEFAULT_CELLS, 2 * master.DEFAULT_CELLS):
        t, cpu = time.perf_counter(), time.process_time()
        r = master.solve(m, a.n0, cells)
        print(f"[3] master X_f=0.5 cells={cells}: {time.perf_counter() - t:.2f} s wall / "
              f"{time.process_time() - cpu:.2f} s CPU, {r.steps} steps, "
              f"residual {r.residual:.1e}, d-hat s {r.dhat[STIFF]:.5f} f {r.dhat[FLOPPY]:.5f}")
    t = time.perf_counter()
    e = master.extrapolated(m, a.n0, master.DEFAULT_CELLS)
    print(f"[3] master Richardson ({e['cells']}): {time.perf_counter() - t:.2f} s, d-hat "
          + ", ".join(f"{s} {e['dhat'][s]:.5f} (grid err of fine {e['dhat_grid_err'][s]:.1e})" for s in m.species))


# --- accuracy-vs-cost ----------------------------------------------------------------------------

def accuracy_vs_cost_args(p):
    add_hmc_arguments(p)
    p.add_argument("--xf", type=float, default=0.5)
    p.add_argument("--out", type=Path, default=OUT / "hmc_accuracy_vs_cost.pdf")


def accuracy_vs_cost(a):
    """Accuracy against run time of the two hmc solvers.

    * sampler: d̂ statistical error (batch means, both species) against wall time, N_p = 100,
      ``--threads`` replicas on as many threads, strain per replica 1e4 … 3.2e5;
    * master equation: grid error of d̂ against wall time, cells 32 … 512, the reference being
      the Richardson extrapolation of the two finest grids (second order).

    Writes the PDF and a CSV of every point beside it.  The workflow's rule
    ``hmc_accuracy_vs_cost`` runs it (``snakemake -c2 results/benchmarks/hmc_accuracy_vs_cost.pdf``).
    """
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
        for sp, c in ((STIFF, "tab:blue"), (FLOPPY, "tab:red")):
            pts = [r for r in rows if r["solver"] == solver and r["species"] == sp]
            ax.loglog([p["wall_s"] for p in pts], [max(p["error"], 1e-12) for p in pts], "o-",
                      color=c, label=f"{'stiff' if sp == STIFF else 'floppy'}")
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


# --- agreement -----------------------------------------------------------------------------------

def agreement_args(p):
    p.add_argument("--np", nargs="+", type=int, default=[100, 400])
    p.add_argument("--xf", nargs="+", type=float, default=[0.1, 0.5, 0.9])
    p.add_argument("--cases", nargs="+", default=["A", "B", "C"])
    p.add_argument("--strain", type=float, default=1e5)
    p.add_argument("--threads", type=int, default=2)


def agreement(a):
    """Raw fixed-N_p HMC against the master equation (prints a table of z-scores).

    z = (d-hat_HMC - d-hat_ME) / err_HMC for each species, with the
    Richardson-extrapolated master equation as reference and synthetic tables.
    Shows the O(1/N_p) finite-particle bias of the HMC (largest for the floppy
    species), which tests/hmc/test_hmc_agreement.py removes by extrapolating in 1/N_p.
    """
    T = tb.load_tables(syn.synthetic_tables(tempfile.mkdtemp(prefix="hmc_agree_")), 0.197)
    print("case  X_f   N_p  species  dhat_HMC   err      dhat_ME   z      reliable")
    for case in a.cases:
        for xf in a.xf:
            m = suspension(T, xf, 0.23, case)
            me = master.extrapolated(m, 0.026, 320)
            for n in a.np:
                r = sampler.run(m, 0.026, n, strain=a.strain, seed=3, replicas=a.threads, threads=a.threads,
                                obs_every=5.0)
                for s in m.species:
                    z = (r["dhat"][s] - me["dhat"][s]) / r["dhat_err"][s]
                    print(f"{case:4s} {xf:4.2f} {n:5d}  {s:7s}  {r['dhat'][s]:.5f}  {r['dhat_err'][s]:.5f}  "
                          f"{me['dhat'][s]:.5f}  {z:+6.2f}  {r['error_reliable']}", flush=True)


# --- master-stability ----------------------------------------------------------------------------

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
    d = lambda x: f"({x[STIFF]:.5f}, {x[FLOPPY]:.5f})"  # noqa: E731
    if sym:
        print(f"[{label}] {cells} cells: symmetric d-hat {d(sym['dhat'])}, max Re lambda "
              f"{sym['stability']['max_eig']:+.3e}/strain (unstable, e-folding {1 / sym['stability']['max_eig']:.3g}"
              f" strain) -> stable d-hat {d(r.dhat)}, max Re lambda {st['max_eig']:+.3e}")
    else:
        print(f"[{label}] {cells} cells: d-hat {d(r.dhat)}, max Re lambda {st['max_eig']:+.3e}/strain "
              f"({'stable' if st['stable'] else 'UNSTABLE'})")
    print(f"      relaxation strain {st['relaxation_strain']:.3g} (advised HMC strain {master.STRAIN_PER_TAU:g} tau = "
          f"{master.STRAIN_PER_TAU * st['relaxation_strain']:.3g}); grid err {g['dhat_grid_err'][STIFF]:.1e}, "
          f"{g['dhat_grid_err'][FLOPPY]:.1e} (same branch: {g['same_branch']}); min n/max n {r.min_density:.2e} "
          f"(central flux: {c.min_density:.2e}, d-hat {d(c.dhat)})")
    eig_t = st["wall_time_s"] + (sym["stability"]["wall_time_s"] if sym else 0.0)
    print(f"      wall: solve incl. stability {t_solve:.2f} s (eigen-analysis {eig_t:.3f} s), grid error {t_grid:.2f} s")
    rows.append({"case": label, "cells": cells, "dhat_s": r.dhat[STIFF], "dhat_f": r.dhat[FLOPPY],
                 "sym_dhat_s": sym["dhat"][STIFF] if sym else "", "sym_dhat_f": sym["dhat"][FLOPPY] if sym else "",
                 "sym_max_eig": sym["stability"]["max_eig"] if sym else "", "max_eig": st["max_eig"],
                 "relaxation_strain": st["relaxation_strain"], "grid_err_s": g["dhat_grid_err"][STIFF],
                 "grid_err_f": g["dhat_grid_err"][FLOPPY], "min_density": r.min_density,
                 "min_density_central": c.min_density, "solve_s": t_solve, "eig_s": eig_t, "grid_err_s_wall": t_grid})


def master_stability_args(p):
    p.add_argument("--cells", type=int, nargs="+", default=[512, 1024])
    p.add_argument("--tables", default=None)
    p.add_argument("--n0", type=float, default=0.093)
    p.add_argument("--xi", type=float, default=0.63)
    p.add_argument("--out", type=Path, default=OUT / "master_stability.csv")


def master_stability(a):
    """Master equation: stability, symmetry breaking, positivity, grid error and their cost.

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

    Writes ``--out`` (default ``results/benchmarks/master_stability.csv``).
    """
    folder = a.tables or dense_tables(tempfile.mkdtemp(prefix="dense_"))
    T = tb.load_tables(folder, 0.197)
    master.solve(suspension(T, 0.5, a.xi, "A"), a.n0, 32)  # numba cache
    rows = []
    for cells in a.cells:
        one(suspension(T, 0.5, a.xi, "A"), a.n0, cells, "dense", rows)
    one(suspension(T, 0.5, 0.23, "A"), 0.026, 512, "phi04", rows)
    smooth = tb.load_tables(syn.synthetic_tables(tempfile.mkdtemp(prefix="syn_")), 0.197)
    one(suspension(smooth, 0.5, 0.23, "A"), 0.026, 512, "smooth_phi04", rows)
    write_csv(a.out, rows)


# --- transient-fit -------------------------------------------------------------------------------

def transient_fit_args(p):
    p.add_argument("--runs", nargs="+", required=True, help="suspension run folders (one X_f)")
    p.add_argument("--tables", required=True, help="hmc tables folder (migration_*.csv, ...)")
    p.add_argument("--n0", type=float, nargs="+", required=True)
    p.add_argument("--xi", type=float, nargs="+", required=True)
    p.add_argument("--cells", type=int, default=512)
    p.add_argument("--stride", type=int, default=10, help="compare every stride-th record")
    p.add_argument("--late", type=float, default=150.0, help="strain from which the late means run")
    p.add_argument("--out", required=True, help="CSV (its sidecar records the runs and records)")


def transient_fit(a):
    """The master equation in time against a B suspension's d̂_α(t), over a grid of (n0, ξ).

    A steady-state calibration (hmc.calibrate.calibrate) fits n0 and ξ to windowed means of
    d̂_α; this asks which (n0, ξ) the approach to the steady state prefers.  The B curve is the
    seeds' mean d̂_α(t) on their common records (hmc.suspension_runs.seed_dhat_series) with the
    standard error over seeds; the model starts from the seeds' first-record centres
    (hmc.suspension_runs.start_profile) and is compared every ``--stride`` records
    (hmc.calibrate.transient_misfit).  Per (n0, ξ) the CSV row holds the rms misfit per species,
    the mean χ² per compared point (a shape measure: the records are correlated), and both d̂
    averaged over ``--late`` to the end, model and B, the model's d̂ at the end and its steady
    state.  The CSV's sidecar records, besides the command and commit, the runs, their common
    records and the last strain.
    """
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
    write_csv(a.out, rows, details={"runs": a.runs, "records": int(t.size),
                                    "strain_end": float(t[-1]), "xf": xf, "cells": a.cells,
                                    "stride": a.stride, "late": a.late})


# --- sensitivity of the calibration to each model input -------------------------------------------

#: the model inputs the sensitivity scales: a table (its values) or the collision cut-off
SENSITIVITY_INPUTS = ("vm_s", "vm_f", "Delta_ss", "Delta_ff", "Delta_sf", "Delta_fs", "delta_cut")


def scaled_tables(folder, confinement, name, factor):
    """The tables of ``folder`` with one input scaled by ``factor`` (a migration velocity or
    collision displacement curve's values, or the collision cut-off δ_cut: every Δ curve ends at
    the new cut, held at its value there, as the tables are held beyond their last offset)."""
    import dataclasses

    import numpy as np

    t = tb.load_tables(folder, confinement, species=SPECIES)
    if name == "delta_cut":
        cut = t.delta_cut * factor

        def recut(c):
            x = np.append(c.x[c.x < cut], cut)
            return tb.Curve(x, c(x))
        return dataclasses.replace(t, delta_cut=cut, collision={k: recut(c) for k, c in t.collision.items()})
    kind, key = name.split("_")
    table = dict(t.migration if kind == "vm" else t.collision)
    table[key] = tb.Curve(table[key].x, table[key].v * factor)
    return dataclasses.replace(t, **{"migration" if kind == "vm" else "collision": table})


def sensitivity_args(p):
    p.add_argument("--tables", required=True, help="hmc tables folder (migration_*.csv, ...)")
    p.add_argument("--pure", required=True, help="B statistics of the pure stiff suspension (bi-stats JSON)")
    p.add_argument("--mixture", required=True, help="B statistics of the X_f = 0.5 mixture (bi-stats JSON)")
    p.add_argument("--confinement", type=float, default=0.197)
    p.add_argument("--cells", type=int, default=512)
    p.add_argument("--eps", type=float, default=0.05, help="relative change of each input (±)")
    p.add_argument("--paper-xi", type=float, required=True, help="the paper's ξ of this system")
    p.add_argument("--inputs", nargs="+", choices=SENSITIVITY_INPUTS, default=list(SENSITIVITY_INPUTS))
    p.add_argument("--solve", type=float, default=None, metavar="RANGE",
                   help="also find, for each input, the change ε* in [−RANGE, RANGE] that gives the "
                        "paper's ξ (Brent's method on the recalibrated ξ; empty where ξ(±RANGE) do not "
                        "bracket it)")
    p.add_argument("--out", required=True, help="CSV (one row per input and sign)")


def solve_input(a, name, pure, mixture):
    """ε* in [−a.solve, a.solve] at which the recalibrated ξ is the paper's (nan where ξ at the two
    ends does not bracket it)."""
    from scipy.optimize import brentq

    def gap(eps):
        c = cal.calibrate(scaled_tables(a.tables, a.confinement, name, 1 + eps), pure, mixture, a.cells)
        return cal.parameters(c)[1] - a.paper_xi

    lo, hi = gap(-a.solve), gap(a.solve)
    if lo * hi > 0:
        print(f"{name}: xi - paper {lo:+.3g} / {hi:+.3g} at ∓{a.solve:g}: not bracketed", flush=True)
        return float("nan")
    eps = brentq(gap, -a.solve, a.solve, xtol=2e-3)
    print(f"{name}: the paper's xi at eps {eps:+.4f}", flush=True)
    return eps


def sensitivity(a):
    """How much each model input would have to change to move the calibrated ξ to the paper's.

    Each input (v_m^s, v_m^f, Δ^ss, Δ^ff, Δ^sf, Δ^fs, δ_cut) is scaled by 1 ± ``--eps`` in turn
    and the paper's two-step calibration (hmc.calibrate.calibrate: n0 to the pure stiff d̂, then ξ
    to both species' d̂ of the mixture) is made again against the same B statistics.  A row per
    input and sign: the recalibrated n0 and ξ and whether ξ is on a bound; per input the
    central difference dξ/dε (from the two signs, or one-sided where one is on a bound) and
    the linear estimate ε* = (ξ_paper − ξ)/(dξ/dε) of the change that would give the paper's ξ,
    and with ``--solve`` the change itself (``eps_solved``, Brent's method).
    """
    import json

    pure, mix = (json.loads(Path(f).read_text()) for f in (a.pure, a.mixture))
    p = (pure["dhat"][STIFF], pure["dhat_err"][STIFF])
    m = (mix["xf"], mix["dhat"][STIFF], mix["dhat_err"][STIFF], mix["dhat"][FLOPPY], mix["dhat_err"][FLOPPY])
    base = cal.calibrate(tb.load_tables(a.tables, a.confinement, species=SPECIES), p, m, a.cells)
    n0, xi = cal.parameters(base)
    print(f"base: n0 {n0:.4g} ± {base['n0']['n0_err']:.2g}, xi {xi:.3g} ± {base['xi']['xi_err']:.2g}"
          f"{' (on its bound)' if base['xi']['on_bound'] else ''}", flush=True)
    rows = []
    for name in a.inputs:
        got = {}
        for sign in (-1, 1):
            c = cal.calibrate(scaled_tables(a.tables, a.confinement, name, 1 + sign * a.eps), p, m, a.cells)
            got[sign] = (*cal.parameters(c), bool(c["xi"]["on_bound"]))
        free = [s for s in (-1, 1) if not got[s][2]]
        if len(free) == 2:
            slope = (got[1][1] - got[-1][1]) / (2 * a.eps)
        elif len(free) == 1 and not base["xi"]["on_bound"]:
            slope = (got[free[0]][1] - xi) / (free[0] * a.eps)
        else:
            slope = float("nan")
        need = (a.paper_xi - xi) / slope if slope == slope and slope != 0 else float("nan")
        solved = float("nan") if a.solve is None else solve_input(a, name, p, m)
        for sign in (-1, 1):
            rows.append({"input": name, "eps": sign * a.eps, "n0": got[sign][0], "xi": got[sign][1],
                         "xi_on_bound": got[sign][2], "n0_base": n0, "xi_base": xi,
                         "dxi_deps": slope, "eps_to_paper_xi": need, "eps_solved": solved})
        print(f"{name}: xi {got[-1][1]:.3g} / {got[1][1]:.3g} at ∓{a.eps:g}; dxi/deps {slope:.3g}; "
              f"to the paper's xi {a.paper_xi:g}: eps {need:+.3g}", flush=True)
    write_csv(a.out, rows, details={"tables": a.tables, "pure": a.pure, "mixture": a.mixture,
                                    "cells": a.cells, "paper_xi": a.paper_xi, "solve": a.solve,
                                    "base": {"n0": n0, "n0_err": base["n0"]["n0_err"], "xi": xi,
                                             "xi_err": base["xi"]["xi_err"],
                                             "xi_on_bound": bool(base["xi"]["on_bound"])}})


#: name → (arguments, command, one line of help)
COMMANDS = {
    "speed": (speed_args, speed, "candidates per second, an X_f point at the error target, the master "
              "solve (--chunks: the chunked kernel) (prints)"),
    "accuracy-vs-cost": (accuracy_vs_cost_args, accuracy_vs_cost,
                         "sampler and master-equation error of d̂ against wall time; + PDF"),
    "agreement": (agreement_args, agreement, "raw fixed-N_p HMC against the master equation, "
                  "z-scores (prints)"),
    "master-stability": (master_stability_args, master_stability,
                         "master equation: stability, symmetry breaking, positivity, grid error, cost"),
    "transient-fit": (transient_fit_args, transient_fit,
                      "the master equation in time against B runs' d̂(t) over (n0, ξ)"),
    "sensitivity": (sensitivity_args, sensitivity,
                    "each model input scaled by 1 ± ε and ξ recalibrated: the change that gives the "
                    "paper's ξ"),
}
