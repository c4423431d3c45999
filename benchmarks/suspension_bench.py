"""Suspensions in the slit: speed, time step against error, the start, contact folds, physics.

    python -m benchmarks suspension NAME [options]   (python -m benchmarks suspension NAME --help)

* ``speed``: strain units per hour, where the time goes, memory (a uniform start, or a
  developed run resumed);
* ``dt``: dt factor and scheme against cost, volume error and trajectories of a resumed run;
* ``start-volume``: the volume error of rest spheres leaving their start, with the start ramp;
* ``fold-remedies``: a run's checkpoint continued with one remedy at a time: does a capsule
  still fold?
* ``walls``: d̂ of each species at each wall (the halves of the slit), their contrast's
  correlation time and the correlation between the walls;
* ``folds``: where and when the capsules of runs fold (species, contact, height, deformation);
* ``physics``: d̂_α(t), n̂_α(y), relaxation and wall layer of suspension runs (+ figure);
* ``starts``: d̂_α(t) of one suspension from several starts, windowed (+ figure);
* ``finite-size``: one suspension at several N (the box growing in x and z): d̂, the wall layer
  and the relaxation time against N (+ figure);
* ``seed-errors``: each single-run d̂ error (slow-mode, batch means, capsules') against the
  scatter of independent seeds: chi²/dof per point and pooled;
* ``multirate``: the slit's global part once per time step against at every stage (capsule-strain
  per hour, volume error, d̂, the distance of the trajectories from a half-step reference, and a
  pair collision's Δ in the same slit);
* ``engine``: this code's suspension engine against a baseline source tree in one batch
  (capsule-strain per hour at N 24 and 96, cost per capsule against N, the volume error, d̂ and
  its pull, a pair collision's Δ against rk2 at 0.25).
"""
from __future__ import annotations

import csv
import json
import math
import re
import resource
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

from bie import mesh as M
from bie import schemes
from bie.errors import BlowUp
from bie.quadrature import QuadratureOptions
from bie.scenes.driver import Output, run
from bie.scenes.suspension import SuspensionConfig, closest_approach, suspension_scene
from bie.solver import DT_FACTOR, START_RAMP, AutoDt, Checks, Solver, dt_policy
from hmc import observables as obs
from hmc import suspension_runs as sruns
from margio import runfolder
from margio import timeseries as ts
from margio.files import atomic_path, checkpoint_meta, source_commit, write_json
from margio.tables import SPECIES as SPECIES_KEY, slit_width

from ._common import resume_copy, scheme_factor
from ._harness import describe, write_csv
from .data_tools import load as load_series

OUT = Path("results/benchmarks")


# --- speed ---------------------------------------------------------------------------------------

def one(n, nsub, f, strain, tmp, slit_tol=1e-4):
    common = dict(ca=(0.2, 0.5), xf=0.5, phi=0.12, n=n, nsub=nsub, dt_factor=f, slit_tol=slit_tol)
    run(SuspensionConfig(**common, strain=0.02), Output(folder=Path(tmp) / f"warm{nsub}_{f}"))
    t = time.perf_counter()
    s = run(SuspensionConfig(**common, strain=strain, record=0.5, checkpoint_every=strain),
            Output(folder=Path(tmp) / f"run{nsub}_{f}"))
    row = _row(s, time.perf_counter() - t, s["strain"], s["steps"], "uniform start")
    row["slit_tol"] = slit_tol
    return row


def resumed(run, f, strain, tmp, scheme="rk2"):
    """A copy of ``run`` resumed for ``strain`` more (after a warm-up of its scene)."""
    resume_copy(run, Path(tmp) / "warm", 0.02, dt_factor=f, scheme=scheme)
    s, meta, wall = resume_copy(run, Path(tmp) / f"resumed_{f}", strain, dt_factor=f,
                                scheme=scheme)
    return _row(s, wall, s["strain"] - meta["t"], s["steps"] - meta["steps"],
                f"from {run} at strain {meta['t']:g}")


def _row(s, wall, strain, steps, start):
    parts = s["session_time_parts_s"]
    total = sum(parts.values())
    row = {"start": start, "n": s["n"], "nsub": s["nsub"], "dt_factor": s["dt_factor"],
           "strain": strain, "steps": steps, "dt": s["dt"], "wall_s": wall,
           "scheme": s["scheme"], "evaluations": schemes.STAGES[s["scheme"]] * steps,
           "strain_per_hour": strain / wall * 3600,
           "ms_per_eval": 1000 * wall / (schemes.STAGES[s["scheme"]] * steps),
           **{f"share_{k}": v / total for k, v in parts.items()},
           "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
           "threads": numba.get_num_threads()}
    return row


def speed_args(p):
    p.add_argument("--n", type=int, default=24)
    p.add_argument("--nsub", type=int, nargs="+", default=[1, 2])
    p.add_argument("--dt-factor", type=float, nargs="+", default=[0.5, 1.0])
    p.add_argument("--strain", type=float, default=1.0)
    p.add_argument("--threads", type=int, default=None)
    p.add_argument("--slit-tol", type=float, default=1e-4,
                   help="GGEM tolerance of a uniform start (a resumed run keeps its own)")
    p.add_argument("--from", dest="run", type=Path, default=None,
                   help="resume a copy of this run folder instead of a uniform start")
    p.add_argument("--variants", nargs="+", type=scheme_factor, default=None,
                   help="with --from: SCHEME:FACTOR pairs instead of --dt-factor (rk2's)")
    p.add_argument("--out", type=Path, default=OUT / "suspension_speed.csv")


def speed(a):
    """Speed of the suspension run: strain units per hour, where the time goes, memory.

    For each (nsub, dt factor) a φ_v = 0.12, X_f = 0.5 suspension (Ca 0.2/0.5, 2a/H = 0.197,
    seed 1) runs ``--strain`` strain units after a short warm-up run (JIT compilation and the
    first FFT plans are not counted), through :func:`bie.scenes.driver.run` itself (a
    :class:`bie.scenes.suspension.SuspensionConfig`, records every 0.5, checkpoint at the
    end).  Reports strain units per hour, ms per velocity evaluation (two per rk2 step), the
    shares of the slit's parts (``session_time_parts_s``: local sum, spreading, wall data, grid
    solve, gather, own-surface, wall-image and near-pair corrections, other) and the process's
    peak resident memory.
    The trajectories of dt factor 1.0 agree with 0.5 to 1e-4 in the centres over 5 strain
    (docs/design.md, section 3.7); its stability margin at nsub 2 is 2.2–2.5
    (``data/benchmarks/dt_sweep.csv``).

    ``--variants SCHEME:FACTOR ...`` (with ``--from``) measures those schemes and dt factors
    instead of rk2 at ``--dt-factor``; ms per evaluation counts each scheme's stages.

    ``--from RUN`` (a run folder with a checkpoint, e.g. ``data/suspension/phi12_xf0.5_n24_nsub2_s1``)
    measures instead a copy of that run resumed for ``--strain`` more: a developed suspension,
    whose capsules have about three times the near partners of the uniform start (176 against
    60 ordered pairs at φ_v 0.12), at its own N, nsub and repulsion.
    """
    if a.threads:
        numba.set_num_threads(a.threads)
    commit = source_commit()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        if a.variants and not a.run:
            a.parser.error("--variants needs --from")
        cases = ([(None, sc, f) for sc, f in a.variants or [("rk2", f) for f in a.dt_factor]]
                 if a.run else [(nsub, "rk2", f) for nsub in a.nsub for f in a.dt_factor])
        for nsub, scheme, f in cases:
            with tempfile.TemporaryDirectory(dir=tmp) as sub:
                r = (resumed(a.run, f, a.strain, sub, scheme) if a.run
                     else one(a.n, nsub, f, a.strain, sub, a.slit_tol))
                r["commit"] = commit
                rows.append(r)
                print({k: (round(v, 4) if isinstance(v, float) else v) for k, v in r.items()},
                      flush=True)
    write_csv(a.out, rows)


# --- dt ------------------------------------------------------------------------------------------

def dt_args(p):
    p.add_argument("run", type=Path)
    p.add_argument("--dt-factor", type=float, nargs="+", default=[1.0, 1.5, 2.0])
    p.add_argument("--variants", nargs="+", type=scheme_factor, default=None,
                   help="SCHEME:FACTOR pairs (instead of --dt-factor, which is rk2's)")
    p.add_argument("--strain", type=float, default=5.0)
    p.add_argument("--threads", type=int, default=None)
    p.add_argument("--out", type=Path, default=OUT / "suspension_dt.csv")


def dt(a):
    """Time step against error in a developed suspension: dt factor, cost, trajectories.

    A copy of the run folder RUN (e.g. ``data/suspension/phi12_xf0.5_n24_nsub2_s1``) is resumed
    from its checkpoint for ``--strain`` at each dt factor with rk2, or at each ``--variants``
    SCHEME:FACTOR (the automatic dt scales with the scheme's stability interval,
    :data:`bie.schemes.STEP_SCALE`).  Reported per run, in the order given: the time step,
    steps, evaluations of the velocity (steps × stages), wall time, the largest volume error
    of any capsule at the end and over the run (``volume_error_max``; a checkpoint from before
    that field counts from its own state), and the largest difference of the capsule centres
    (x, y) and of Taylor D from the first run at their last common record.  The suspension is
    chaotic: the differences grow with strain for any two runs, so compare them with each
    other and with the first factor's against half of it.
    """
    if a.threads:
        numba.set_num_threads(a.threads)
    rows, ref = [], None
    with tempfile.TemporaryDirectory() as tmp:
        for i, (scheme, f) in enumerate(a.variants or [("rk2", f) for f in a.dt_factor]):
            name = f"{i}_f{f}_{scheme}"         # a variant may be given twice (a repeat)
            s, meta, wall = resume_copy(a.run, Path(tmp) / name, a.strain, dt_factor=f,
                                        scheme=scheme)
            series = load_series(Path(tmp) / name)
            last = series[-1]
            steps = s["steps"] - meta["steps"]
            row = {"run": str(a.run), "from_strain": meta["t"], "strain": a.strain,
                   "dt_factor": f, "scheme": scheme, "dt_last": s["dt"], "steps": steps,
                   "evaluations": steps * schemes.STAGES[scheme], "wall_s": wall,
                   "max_volume_error": max(abs(v) for v in s["volume_error"]),
                   # over the whole run (before this field existed, the checkpoint's start)
                   "max_volume_error_run": max(s["volume_error_max"])}
            if ref is None:
                ref = last
            row.update({"max_dx_vs_first": abs(last[:, 3] - ref[:, 3]).max(),
                        "max_dy_vs_first": abs(last[:, 4] - ref[:, 4]).max(),
                        "max_dD_vs_first": abs(last[:, 6] - ref[:, 6]).max(),
                        "threads": numba.get_num_threads(), "commit": source_commit()})
            rows.append(row)
            print({k: (f"{v:.4g}" if isinstance(v, float) else v) for k, v in row.items()},
                  flush=True)
    write_csv(a.out, rows)


# --- start-volume --------------------------------------------------------------------------------

def start_volume_args(p):
    p.add_argument("--variants", nargs="+", type=scheme_factor,
                   default=[("rk2", 1.0), ("rkc4", 0.75)])
    p.add_argument("--seed", type=int, default=3)
    p.add_argument("--xf", type=float, default=0.0)
    p.add_argument("--phi", type=float, default=0.12)
    p.add_argument("--n", type=int, default=24, help="capsules")
    p.add_argument("--nsub", type=int, default=2, help="mesh level")
    p.add_argument("--strain", type=float, default=5.0)
    p.add_argument("--ramp", type=float, nargs="+", default=[START_RAMP])
    p.add_argument("--out", type=Path, default=OUT / "start_volume.csv")


def start_volume(a):
    """The volume error of a suspension leaving its rest spheres: the start ramp.

    Capsules leave their rest shapes fastest in their first strain, where one long step of a
    stretched scheme (rkc*, :data:`bie.schemes.STEP_SCALE`) leaves a volume error the later
    steps pull back.  Each SCHEME:FACTOR variant steps the suspension scene of ``--seed``
    (``--n`` capsules, default 24, at ``--nsub``, default 2) from rest with
    :class:`bie.solver.AutoDt` (``--ramp`` strain of ramp, 0: none) for ``--strain`` and
    reports the largest |V/V0 − 1| of any capsule after the first step and over the run
    (``Solver.volume_error_max``), the first and the last step, and the steps taken.
    """
    rows, commit = [], source_commit()
    for scheme, f in a.variants:
        for ramp in a.ramp:
            scene, _, _ = suspension_scene((0.2, 0.5), a.xf, a.phi, a.n, 0.197, a.nsub, a.seed,
                                           repulsion=(0.1, 1.0))
            s = Solver(scene, scheme=scheme, dt_policy=AutoDt(f, ramp=ramp))
            first_dt = s.step()
            first = float(s.volume_error_max.max())
            last_dt = first_dt
            while s.t < a.strain - 1e-12:
                last_dt = s.step()
            rows.append({"scheme": scheme, "dt_factor": f, "ramp": ramp, "seed": a.seed,
                         "xf": a.xf, "phi": a.phi, "strain": s.t, "steps": s.steps,
                         "first_dt": first_dt, "last_dt": last_dt,
                         "volume_error_first_step": first,
                         "volume_error_max": float(s.volume_error_max.max()), "commit": commit})
            print({k: (f"{v:.4g}" if isinstance(v, float) else v) for k, v in rows[-1].items()},
                  flush=True)
    write_csv(a.out, rows)


# --- fold-remedies -------------------------------------------------------------------------------

FINE_NEAR = QuadratureOptions(order=4, near=3.0, max_level=6)
PATTERN = re.compile(r"^(base|near|nofold|every|dt|range|strength|bending)([0-9.eE+-]*)$")


def run_dt_factor(meta: dict) -> float:
    """The dt factor of the run's last session (its checkpoint's history)."""
    history = meta.get("history") or [{}]
    if history[-1].get("dt") is not None:
        raise SystemExit("fold_remedies: the run used a fixed dt; only automatic dt runs are continued")
    return float(history[-1].get("dt_factor") or DT_FACTOR)


def run_integration(meta: dict) -> tuple[str, str]:
    """The scheme and multirate setting of the run's last session (rk2 at every stage where its
    history predates them)."""
    last = (meta.get("history") or [{}])[-1]
    return last.get("scheme") or "rk2", last.get("multirate") or "off"


def parse_variant(name: str, cfg: dict, dt_factor: float = 1.0, scheme: str = "rk2",
                  multirate: str = "off") -> dict:
    """The settings of one variant: the run's (``cfg``, a checkpoint config, its ``dt_factor``,
    ``scheme`` and ``multirate``) with one change (``dtF``: factor F in place of the run's; a
    scheme's name, :data:`bie.schemes.SCHEMES`: that scheme; ``every``: the slit's field at every
    stage, multirate off)."""
    rep = list(cfg["repulsion"]) if cfg["repulsion"] else [0.1, 0.0]
    out = {"dt_factor": dt_factor, "quadrature": None, "repulsion": rep, "bending": cfg["bending"],
           "fold_check": name != "nofold", "scheme": scheme, "multirate": multirate}
    if name in schemes.SCHEMES:
        out["scheme"] = name
        return out
    m = PATTERN.match(name)
    if not m or (m.group(1) in ("base", "near", "nofold", "every")) != (m.group(2) == ""):
        raise SystemExit(f"fold_remedies: unknown variant {name!r} (base, near, nofold, every, dtF, "
                         f"rangeD, strengthE, bendingB, or a scheme: {', '.join(schemes.SCHEMES)})")
    kind, val = m.group(1), (float(m.group(2)) if m.group(2) else None)
    if kind == "every":
        out["multirate"] = "off"
    elif kind == "dt":
        out["dt_factor"] = val
    elif kind == "near":
        out["quadrature"] = FINE_NEAR
    elif kind == "range":
        out["repulsion"] = [val, rep[1]]
    elif kind == "strength":
        out["repulsion"] = [rep[0], val]
    elif kind == "bending":
        out["bending"] = val
    return out


def fold_measures(x, faces) -> dict:
    """``sharpest_fold_deg`` (:func:`bie.mesh.sharpest_fold_deg`: 90 where the solver's fold
    check stops a run) and ``min_quality`` of one capsule."""
    return {"sharpest_fold_deg": M.sharpest_fold_deg(x, faces),
            "min_quality": M.measures(x, faces).min_quality}


def checkpoint_scene(ckpt: Path, **changes):
    """The scene of a checkpointed suspension (its configuration's start, box and settings), with
    ``changes`` (``bending``, ``quadrature``, ``repulsion``) in place of the run's: (scene, box,
    species)."""
    cfg = checkpoint_meta(ckpt)["config"]
    settings = {"bending": cfg["bending"], "quadrature": None,
                "repulsion": None if cfg["repulsion"] is None else tuple(cfg["repulsion"]), **changes}
    return suspension_scene(tuple(cfg["ca"]), cfg["xf"], cfg["phi"], cfg["n"], cfg["confinement"], cfg["nsub"],
                            cfg["seed"], slit_tol=cfg["slit_tol"], start=cfg.get("start", "random"),
                            aspect=cfg.get("aspect", 1.0), radii=tuple(cfg.get("radii", (1.0, 1.0))), **settings)


def continue_run(ckpt: Path, to: float, variant: dict, trace: int | None = None,
                 trace_rows: list | None = None) -> dict:
    """Continue the checkpointed suspension to strain ``to`` with the variant's settings;
    with ``trace`` (a capsule), append to ``trace_rows`` at every record its sharpest fold
    angle, element quality and nearest node of another capsule."""
    scene, box, species = checkpoint_scene(ckpt, bending=variant["bending"], quadrature=variant["quadrature"],
                                           repulsion=tuple(variant["repulsion"]))
    if variant.get("multirate", "off") != "off":
        scene.green.hold(variant["multirate"])
    solver = Solver(scene, scheme=variant.get("scheme", "rk2"), dt_policy=dt_policy(None, variant["dt_factor"]),
                    checks=Checks(fold=variant["fold_check"]))
    solver.restore(ckpt)
    t0, steps0 = solver.t, solver.steps
    seen = {"closest": math.inf, "at": t0}

    def watch(s):
        xs = s.positions()
        gap = closest_approach(xs, box.periods)[0]
        if gap < seen["closest"]:
            seen.update(closest=gap, at=s.t)
        if trace is not None:
            x, faces = xs[trace], scene.capsules[trace].faces
            others = [o for k, o in enumerate(xs) if k != trace]
            near = closest_approach([x, np.concatenate(others)], box.periods)[0] if others else math.inf
            trace_rows.append({"strain": s.t, "capsule": trace, **fold_measures(x, faces),
                               "nearest_other": near})

    solver.add_task(watch, 0.5)
    solver.tasks[-1].next = (math.floor(t0 / 0.5 + 1e-9) + 1) * 0.5
    row = {"from_strain": t0, "to": to, "folded": "", "fold_species": "", "fold_strain": "", "message": ""}
    wall = time.perf_counter()
    try:
        solver.evolve(to)
    except BlowUp as e:
        c = e.capsule
        row.update(folded=c if c is not None else "?", fold_strain=solver.t,
                   fold_species=int(species[c]) if c is not None else "",
                   message=" ".join(str(e).split())[:200])
    row.update(reached=solver.t, closest=seen["closest"], closest_at=seen["at"],
               steps=solver.steps - steps0, dt_last=solver.last_dt,
               wall_s=time.perf_counter() - wall,
               repulsion_events=getattr(scene, "repulsion_events", ""))
    return row


def fold_remedies_args(p):
    p.add_argument("run", type=Path, help="a suspension run folder with checkpoint.npz")
    p.add_argument("--to", type=float, required=True, help="strain to continue to")
    p.add_argument("--variants", nargs="+", default=["base"])
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--trace", type=int, default=None,
                   help="a capsule whose sharpest fold angle, quality and nearest other capsule "
                        "are written at every record to <out>_trace.csv")
    p.add_argument("--out", type=Path, default=OUT / "fold_remedies.csv")
    p.add_argument("--dry-run", action="store_true",
                   help="print each variant's settings (JSON, one line each) and run nothing")


def fold_remedies(a):
    """Contact folds of floppy capsules at nsub 2: which remedy carries a run past one.

    RUN's checkpoint (e.g. ``data/suspension/phi12_xf0.5_n24_nsub2_r0.25_strat_s5`` at strain
    300, whose continuation folded floppy capsule 3 at strain 314.9) is continued to STRAIN
    with the run's own settings changed by one remedy at a time:

    * ``base``: unchanged, the scheme and multirate setting of the run's last session too (it
      must meet the fold again: the run is deterministic on one thread);
    * a scheme's name (``rk2``, ``rkc4``, ...): that time integrator in place of the run's;
    * ``every``: the slit's field at every stage in place of the run's multirate setting;
    * ``dtF``: time-step factor F in place of the run's (its last session's, 1 for the committed runs);
    * ``near``: finer near-field quadrature (Dunavant degree 4, nearly singular below 3
      circumradii, 6 subdivision levels, against 2, 2 and 4);
    * ``rangeD``, ``strengthE``: repulsion range d0 or strength ε (:mod:`bie.repulsion`);
    * ``bendingB``: bending modulus B (:mod:`bie.bending`);
    * ``nofold``: the solver's fold check off (the other checks stay): does the fold heal, or
      does the capsule fail another way?

    Per variant: the strain reached, the folded capsule (if one folded), its species and its
    nearest partner's distance, the closest approach between capsules over the continuation,
    the repulsion events, steps and wall time.  The state is recorded every 0.5 strain, as the
    run records it, so that the base variant takes the run's own time steps.  A rerun adds its
    rows to ``--out`` (replacing those of the same run, variant and end).
    """
    numba.set_num_threads(a.threads)
    ckpt = a.run / "checkpoint.npz"
    meta = checkpoint_meta(ckpt)
    cfg, factor = meta["config"], run_dt_factor(meta)
    scheme, multirate = run_integration(meta)
    if a.dry_run:
        for name in a.variants:
            v = parse_variant(name, cfg, factor, scheme, multirate)
            q = v["quadrature"]
            print(json.dumps({"variant": name, **v, "quadrature": None if q is None else
                              {"order": q.order, "near": q.near, "max_level": q.max_level}}))
        return
    # a rerun adds its variants to the CSV (replacing the rows of the same run, variant and end)
    rows = list(csv.DictReader(a.out.open())) if a.out.exists() else []
    for name in a.variants:
        rows = [r for r in rows if (r["run"], r["variant"], float(r["to"])) != (str(a.run), name, a.to)]
        v = parse_variant(name, cfg, factor, scheme, multirate)
        trace_rows = []
        row = {"run": str(a.run), "variant": name, "dt_factor": v["dt_factor"],
               "scheme": v["scheme"], "multirate": v["multirate"],
               "repulsion": "/".join(f"{x:g}" for x in v["repulsion"]), "bending": v["bending"],
               "quadrature": "fine" if v["quadrature"] else "default",
               **continue_run(ckpt, a.to, v, a.trace, trace_rows), "threads": a.threads,
               "commit": source_commit()}
        rows.append(row)
        print({k: (f"{x:.4g}" if isinstance(x, float) else x) for k, x in row.items()}, flush=True)
        write_csv(a.out, rows, keeps_rows=True)
        if a.trace is not None and trace_rows:
            tr = a.out.with_name(a.out.stem + "_trace.csv")
            old = list(csv.DictReader(tr.open())) if tr.exists() else []
            old = [r for r in old if (r["variant"], float(r["to"])) != (name, a.to)]
            write_csv(tr, old + [{"variant": name, "to": a.to, **r} for r in trace_rows],
                      keeps_rows=True)


# --- physics -------------------------------------------------------------------------------------

SPECIES = ("stiff", "floppy")


def analyse(run: Path, windows, bins: int, master=None) -> dict:
    summary = json.loads((run / "summary.json").read_text()) if (run / "summary.json").exists() else {}
    if not summary and (run / "checkpoint.npz").exists():
        # a run still going: its configuration from the last checkpoint
        summary = checkpoint_meta(run / "checkpoint.npz")["config"]
    t, y, sp = runfolder.read_series(run / "series.csv")
    H = slit_width(summary.get("confinement", 0.197))
    radii = [float(r) for r in summary.get("radii", [1.0, 1.0])]  # of the stiff and the floppy species
    kinds, dhat_t = obs.dhat_series(y, sp, H)
    fits = {SPECIES[k]: sruns.relaxation_fit(t, dhat_t[:, i]) if t.size >= 8 else None
            for i, k in enumerate(kinds)}
    w = [x for x in windows if x <= t[-1] + 1e-9]
    if len(w) >= 2:
        edges, nh, rec = sruns.nhat_windows(t, y, sp, H, w, bins, radius=min(radii))
    else:
        edges, nh, rec = None, None, None
    try:
        st = sruns.trajectory_statistics(t, y, sp, H, n_bins=bins, radius=min(radii))
        stationary = {"dhat": st["dhat"].tolist(), "dhat_err": st["dhat_err"].tolist(),
                      "burn_strain": st["burn_strain"], "tau": st["tau"],
                      "capsule_memory": st["capsule_memory"], "memory_limit": st["memory_limit"],
                      "error_reliable": st["error_reliable"]}
    except ValueError as e:
        stationary = {"reason": str(e)}
    layer = obs.wall_gaps(y, sp, H, radii)["min"]
    # does a capsule forget where it started?  correlation over the capsules of each one's mean
    # |y − H/2| in the first 10 strain and the last 50 (near 0: mixed; near 1: layers kept)
    dist = np.abs(y - H / 2)
    first, last = dist[t <= t[0] + 10].mean(axis=0), dist[t >= t[-1] - 50].mean(axis=0)
    start_memory = float(np.corrcoef(first, last)[0, 1]) if sp.size >= 3 else None
    model_t = None
    if master is not None:
        # the margination model in time from the same (uniform) start: hmc.master.transient
        from hmc import master as me
        from hmc import tables as tb
        from hmc.model import present_species, suspension

        xf = float(summary.get("xf", 0.0))
        T = tb.load_tables(master["tables"], summary.get("confinement", 0.197),
                           species=present_species(xf))
        # from the run's own start: a Gaussian kernel density (width 0.25a, as fig5, mirrored at the
        # wall-contact planes) of each species' initial centres
        init = {SPECIES_KEY[k]: obs.kernel_profile(y[0, sp == k], H, 0.25) for k in kinds}
        r = me.transient(suspension(T, xf, master["xi"]), master["n0"], float(t[-1]),
                         every=float(np.mean(np.diff(t))), cells=master["cells"], nhat_init=init)
        model_t = {"n0": master["n0"], "xi": master["xi"], "tables": str(master["tables"]),
                   "strain": r["strain"].tolist(),
                   "dhat": {SPECIES[SPECIES_KEY.index(a)]: v.tolist() for a, v in r["dhat"].items()}}
    return {
        "model_transient": model_t,
        "run": str(run), "status": summary.get("status", "running"),
        "failure": summary.get("failure"), "n": int(sp.size), "nsub": summary.get("nsub"),
        "xf": summary.get("xf"), "phi": summary.get("phi"), "H": H,
        "strain_reached": float(t[-1]), "records": int(t.size),
        "species": [SPECIES[k] for k in kinds],
        "strain": t.tolist(), "dhat_t": dhat_t.tolist(), "wall_layer_t": layer.tolist(),
        "relaxation": fits,
        "windows": None if edges is None else {"strain_edges": list(map(float, w)),
                                               "records": rec.tolist(),
                                               "y_edges": edges.tolist(), "nhat": nh.tolist()},
        "stationary": stationary,
        "start_memory": start_memory,
        "dhat_first_last_10": [dhat_t[t <= t[0] + 10].mean(axis=0).tolist(),
                               dhat_t[t >= t[-1] - 10].mean(axis=0).tolist()],
        "wall_s": summary.get("wall_s"),
    }


def plot(results, path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = {"stiff": "tab:blue", "floppy": "tab:red"}
    styles = ["-", "--", ":", "-."]
    fig, ax = plt.subplots(1, 4, figsize=(17, 4.2))
    for r, ls in zip(results, styles):
        label = f"N={r['n']} nsub {r['nsub']} X_f={r['xf']}"
        t = np.array(r["strain"])
        d = np.array(r["dhat_t"])
        for i, s in enumerate(r["species"]):
            ax[0].plot(t, d[:, i], ls, color=colours[s], lw=1, label=f"{s}, {label}")
            f = r["relaxation"][s]
            if f and f.get("tau"):
                tt = t - t[0]
                ax[0].plot(t, f["d_inf"] + (f["d_0"] - f["d_inf"]) * np.exp(-tt / f["tau"]), ls,
                           color="k", lw=0.8)
        m = r.get("model_transient")
        if m is not None:
            for s, d in m["dhat"].items():
                ax[0].plot(m["strain"], d, ls, color=colours[s], lw=2.2, alpha=0.45,
                           label=f"{s}, master eq. n0={m['n0']:g} ξ={m['xi']:g}")
        ax[3].plot(t, r["wall_layer_t"], ls, color="k", lw=1, label=label)
        if r["windows"] is not None:
            ye = np.array(r["windows"]["y_edges"])
            yc = 0.5 * (ye[1:] + ye[:-1]) / r["H"]
            nh = np.array(r["windows"]["nhat"])
            we = r["windows"]["strain_edges"]
            cmap = plt.get_cmap("viridis")
            for k in range(nh.shape[0]):
                for i, s in enumerate(r["species"]):
                    a = ax[1] if s == "stiff" else ax[2]
                    a.plot(yc, nh[k, i], ls, color=cmap(k / max(1, nh.shape[0] - 1)), lw=1,
                           label=f"{we[k]:g}–{we[k + 1]:g} ({label})")
    ax[0].set(xlabel="strain γ̇t", ylabel="d̂ = 2 d̄/H", title="d̂_α(t) (black: exponential fit; thick: model)")
    ax[1].set(xlabel="y/H", ylabel="n̂ = n/n0", title="n̂ stiff, by strain window")
    ax[2].set(xlabel="y/H", ylabel="n̂ = n/n0", title="n̂ floppy, by strain window")
    ax[3].set(xlabel="strain γ̇t", ylabel="min(y_c) − a (mean of both walls)",
              title="wall layer (centroid proxy)")
    for a in ax:
        a.legend(fontsize=6)
    fig.tight_layout()
    for ext in (".png", ".pdf"):
        with atomic_path(path.with_suffix(ext), suffix=ext) as tmp:
            fig.savefig(tmp, dpi=130)
    plt.close(fig)


def physics_args(p):
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--windows", type=float, nargs="+", default=[0, 25, 50, 100, 200, 300])
    p.add_argument("--bins", type=int, default=12)
    p.add_argument("--out", type=Path, default=OUT / "suspension_physics")
    p.add_argument("--master-tables", type=Path, default=None,
                   help="overlay the master equation in time from the uniform start (hmc tables)")
    p.add_argument("--n0", type=float, default=0.093, help="model n0 (default: the paper's φ_v 0.12)")
    p.add_argument("--xi", type=float, default=0.63, help="model ξ (default: the paper's φ_v 0.12)")
    p.add_argument("--cells", type=int, default=256)


def physics(a):
    """Physics of suspension runs: d̂_α(t), n̂_α(y) as it forms, relaxation, wall layer.

    Each RUN is a ``python -m bie suspension`` folder (series.csv, summary.json; a run still
    going or one that failed is read up to its last record).  Per run, from
    :mod:`hmc.observables` (nothing computed twice): d̂_α(t) of each species, the exponential
    relaxation fit of d̂_α(t) (``relaxation_fit``: τ, d̂_∞, resolved or not), n̂_α(y) over the
    strain windows (``nhat_windows``; windows beyond the record are dropped), the stationary
    statistics where the record allows (``trajectory_statistics``), and the wall-layer proxy
    δ(t) = mean over both walls of the smallest centre-to-wall distance minus a (a sphere's
    gap; the centroid-based stand-in for the cell-free layer), and whether the capsules keep
    their layers: ``start_memory`` (correlation over the capsules of each one's mean
    |y − H/2| in the first 10 and the last 50 strain) and the stationary window's
    ``capsule_memory``.  With ``--master-tables``, the margination model in time from the
    run's own start (``hmc.master.transient`` from a Gaussian kernel density, width 0.25a, of
    each species' initial centres; n0 and ξ given, the paper's φ_v = 0.12 values by default)
    is drawn beside d̂_α(t).  Writes ``OUT/<run>.json`` and one figure
    ``OUT/suspension_physics.png`` (+ .pdf) with all runs overlaid.
    """
    master = None if a.master_tables is None else {"tables": a.master_tables, "n0": a.n0,
                                                    "xi": a.xi, "cells": a.cells}
    a.out.mkdir(parents=True, exist_ok=True)
    results = []
    for folder in a.runs:
        r = analyse(folder, a.windows, a.bins, master)
        write_json(a.out / f"{folder.name}.json", r)
        describe(a.out / f"{folder.name}.json")
        results.append(r)
        fits = {s: (None if f is None else (f.get("tau"), f.get("tau_err"), f.get("resolved")))
                for s, f in r["relaxation"].items()}
        print(f"{folder.name}: {r['status']}, strain {r['strain_reached']:g}, d̂ first/last 10 "
              f"{np.round(r['dhat_first_last_10'], 4).tolist()} ({r['species']}), "
              f"relaxation (τ, err, resolved) {fits}, memory of the start {r['start_memory']:.2f}, "
              f"capsule memory {r['stationary'].get('capsule_memory', float('nan')):.2f}")
    plot(results, a.out / "suspension_physics")
    print(f"wrote {a.out}/suspension_physics.png")


def _save_png(fig, out) -> None:
    """Save ``fig`` as the PNG beside the CSV ``out`` (atomically) and close it."""
    import matplotlib.pyplot as plt

    png = Path(out).with_suffix(".png")
    fig.tight_layout()
    with atomic_path(png) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    print(f"wrote {png}")


# --- start independence --------------------------------------------------------------------------

def starts_args(p):
    p.add_argument("--start", nargs="+", action="append", required=True, metavar=("NAME", "RUN"),
                   help="a start's name and its runs (seeds of one suspension); repeat per start")
    p.add_argument("--window", type=float, default=25.0, help="strain of the windows compared")
    p.add_argument("--until", type=float, default=None, help="compare up to this strain (default: "
                   "the shortest run)")
    p.add_argument("--fit-from", type=float, default=100.0,
                   help="the windows from this strain on fit the spread's decay, spread = A e^(-t/tau)")
    p.add_argument("--agree", type=float, default=0.01,
                   help="the spread at which the fit says the starts agree")
    p.add_argument("--out", required=True, help="CSV of the windows (its PNG beside it)")


def starts(a):
    """d̂_α(t) of one suspension run from several starts (random, stratified, inverted, ...).

    Per start, the seeds' mean d̂_α(t) on their common records (hmc.suspension_runs.seed_dhat_series)
    and its standard error over the seeds (none for one seed), averaged over windows of
    ``--window`` strain, up to the longest start (a start that ended earlier leaves its cells
    empty).  Per window, the CSV has every start's d̂_s and d̂_f with that error and the largest
    difference between the starts that reach it (``spread_s``, ``spread_f``);
    the PNG draws d̂_α(t) of every start.  Starts agree once the spread stays within the
    seeds' errors; the spread's decay from ``--fit-from`` on is fitted log-linearly
    (:func:`hmc.suspension_runs.spread_decay`: τ and the strain at which it reaches ``--agree``, printed and in
    the sidecar, which also records the runs of each start).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = {}
    H = None
    for name, *runs in a.start:
        if not runs:
            raise SystemExit(f"starts: --start {name} names no run")
        series = [runfolder.read_series(Path(r) / "series.csv") for r in runs]
        cfg = runfolder.run_record(runs[0])[1]
        conf = float(cfg.get("config", cfg).get("confinement", 0.197))
        H = slit_width(conf) if H is None else H
        groups[name] = (runs, sruns.seed_dhat_series(series, H))
    # every window up to the longest start; a start shorter than a window leaves it empty
    end = max(g[1][0][-1] for g in groups.values())
    end = end if a.until is None else min(end, a.until)
    edges = np.arange(0.0, end + 1e-9, a.window)
    rows = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        row = {"strain_lo": lo, "strain_hi": hi}
        vals = {}
        for name, (_, (t, kinds, mean, err)) in groups.items():
            m = (t >= lo) & (t < hi)
            for i, k in enumerate(kinds):
                key = sruns.SPECIES_KEYS[int(k)]
                if not m.any():
                    row[f"{name}_{key}"] = row[f"{name}_{key}_err"] = ""
                    continue
                row[f"{name}_{key}"] = float(mean[m, i].mean())
                row[f"{name}_{key}_err"] = float(err[m, i].mean()) if err is not None else ""
                vals.setdefault(key, []).append(row[f"{name}_{key}"])
        for key in SPECIES_KEY:
            v = vals.get(key, [])
            row[f"spread_{key}"] = float(max(v) - min(v)) if len(v) > 1 else ""
        rows.append(row)
    fits = {key: sruns.spread_decay(rows, key, a.fit_from, a.agree) for key in SPECIES_KEY} if len(groups) > 1 else {}
    for key, f in fits.items():
        print(f"spread of d-hat_{key} between the starts: " + (
            f"tau {f['tau']:.0f} strain, {a.agree:g} at strain {f['agree_at']:.0f} "
            f"(fit of {f['windows']} windows from {a.fit_from:g})" if f["tau"] else
            f"no decay fitted ({f['windows']} windows from {a.fit_from:g})"))
    write_csv(a.out, rows, details={"starts": {n: g[0] for n, g in groups.items()}, "window": a.window,
                                    "spread_decay": fits, "fit_from": a.fit_from, "agree": a.agree})
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8), sharey=True)
    colors = plt.get_cmap("tab10")
    for c, (name, (runs, (t, kinds, mean, err))) in enumerate(groups.items()):
        for i, k in enumerate(kinds):
            key = sruns.SPECIES_KEYS[int(k)]
            axis = ax[SPECIES_KEY.index(key)]
            axis.plot(t, mean[:, i], color=colors(c), lw=1.0, label=f"{name} ({len(runs)} seed{'s' if len(runs) > 1 else ''})")
            if err is not None:
                axis.fill_between(t, mean[:, i] - err[:, i], mean[:, i] + err[:, i], color=colors(c),
                                  alpha=0.2, lw=0)
    for axis, key in zip(ax, ("stiff", "floppy")):
        axis.set_title(f"{key} species")
        axis.set_xlabel("strain")
        axis.grid(alpha=0.3)
    ax[0].set_ylabel(r"$\hat d_\alpha(t)$ (mean over seeds ± their standard error)")
    ax[1].legend(fontsize=8)
    _save_png(fig, a.out)


# --- where capsules fold --------------------------------------------------------------------------

def folds_args(p):
    p.add_argument("runs", nargs="+", help="run folders (those that did not fold count their strain)")
    p.add_argument("--out", required=True, help="CSV, a row per fold (its PNG beside it)")


def _fold_row(run, summary, event, rec) -> dict:
    """One fold: the capsule, its neighbour and the suspension at the last record up to the fold,
    with where the folding capsule stands among its species' records over the whole run."""
    sp = np.asarray(summary["species"], int)
    radii = np.asarray(summary.get("radii") or [1.0, 1.0], float)
    H = float(summary["box"][1])
    t = rec[:, 0, 0]
    k = int(np.searchsorted(t, event["strain"] + 1e-9) - 1)
    if k < 0:
        raise SystemExit(f"folds: {run}: no record before the fold at strain {event['strain']:g}")
    i, j = event["capsule"], event["neighbour"]
    y, D = rec[:, :, 4], rec[:, :, 6]
    same = sp == sp[i]
    # |y - H/2| / (H/2): 0 at the centre plane, 1 at a wall
    r = np.abs(y - H / 2) / (H / 2)
    return {"run": Path(run).name, "start": summary.get("start") or "random", "n": summary["n"],
            "xf": summary["xf"], "phi": summary["phi"], "fold_strain": event["strain"],
            "record_strain": float(t[k]), "capsule": i, "ca": summary["ca"][sp[i]],
            "neighbour": "" if j is None else j, "neighbour_ca": "" if j is None else summary["ca"][sp[j]],
            "gap": "" if event["gap"] is None else event["gap"],
            "r": float(r[k, i]), "wall_gap": float(min(y[k, i], H - y[k, i]) - radii[sp[i]]),
            "D": float(D[k, i]), "neighbour_r": "" if j is None else float(r[k, j]),
            "r_percentile": float(np.mean(r[:, same] < r[k, i])),
            "D_percentile": float(np.mean(D[:, same] < D[k, i])),
            "species_outer_share": float(np.mean(r[k, same] > np.median(r[k]))),
            "run_strain": float(t[-1] - t[0])}


def folds(a):
    """Where and when the capsules of suspension runs fold.

    Per run that ended on a fold (:func:`margio.runfolder.fold_event`), the folding capsule at the
    last record up to the fold: its Ca, the neighbour it touched (its Ca and gap, from the failure
    line), its r = |y − H/2|/(H/2) and gap to the nearer wall, its Taylor D, and where r and D
    stand among the records of its species over the whole run (``r_percentile``,
    ``D_percentile``: 0.5 for a capsule that folds where its species usually is), and the share
    of its species outside the median r of all capsules then (``species_outer_share``: 0.5
    for a mixed suspension, near 1 for that species at the walls).  Printed and in the sidecar:
    the folds, strain and floppy capsule-strain of every start and N (a run from before the
    start option counted as random).  The PNG draws the species' r and D over the runs with the folds
    on them.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows, strain, pool = [], {}, {}
    for run in a.runs:
        summary = runfolder.read_summary(run)
        if summary is None:
            raise SystemExit(f"folds: {run} has no summary.json (still running?)")
        if "species" not in summary:
            raise SystemExit(f"folds: {run}: its summary has no species (not a suspension run)")
        rec = runfolder.read_records(Path(run) / runfolder.SERIES)
        # a run from before the start option was a random start
        group = (summary.get("start") or "random", int(summary["n"]))
        span = float(rec[-1, 0, 0] - rec[0, 0, 0])
        floppy = int((rec[0, :, 2] == 1).sum())
        g = strain.setdefault(group, {"folds": 0, "strain": 0.0, "floppy_capsule_strain": 0.0})
        g["strain"] += span
        g["floppy_capsule_strain"] += span * floppy
        event = runfolder.fold_event(summary)
        if event is None:
            continue
        g["folds"] += 1
        rows.append(_fold_row(run, summary, event, rec))
        sp = rec[0, :, 2].astype(int)
        s, H = sp[event["capsule"]], float(summary["box"][1])
        pool.setdefault(summary["ca"][s], ([], []))
        pool[summary["ca"][s]][0].append((np.abs(rec[:, sp == s, 4] - H / 2) / (H / 2)).ravel())
        pool[summary["ca"][s]][1].append(rec[:, sp == s, 6].ravel())
    if not rows:
        raise SystemExit("folds: none of the runs ended on a fold")
    per_start = []
    for (start, n), g in sorted(strain.items()):
        per_start.append({"start": start, "n": n, **g})
        k = g["folds"]
        print(f"{start}, N {n}: {k} fold{'s' if k != 1 else ''} in {g['strain']:.0f} strain, "
              f"{g['floppy_capsule_strain']:.0f} floppy capsule-strain"
              + (f" (one per {g['floppy_capsule_strain'] / k:.0f})" if k else ""))
    write_csv(a.out, rows, details={"runs": [str(r) for r in a.runs], "per_start": per_start})
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
    for ca, (rs, Ds) in sorted(pool.items()):
        ax[0].hist(np.concatenate(rs), bins=40, range=(0, 1), density=True, histtype="step",
                   label=f"Ca {ca:g}: every record of the runs that folded")
        ax[1].hist(np.concatenate(Ds), bins=40, density=True, histtype="step")
    for row in rows:
        c = {"random": "C1", "stratified": "C2", "inverted": "C3"}.get(row["start"], "k")
        ax[0].axvline(row["r"], color=c, lw=1, alpha=0.8)
        ax[1].axvline(row["D"], color=c, lw=1, alpha=0.8)
    for name, c in (("random", "C1"), ("stratified", "C2"), ("inverted", "C3")):
        ax[0].plot([], [], color=c, label=f"a fold ({name} start)")
    ax[0].set_xlabel(r"$r = |y - H/2| / (H/2)$")
    ax[1].set_xlabel("Taylor D")
    ax[0].set_ylabel("density")
    ax[0].legend(fontsize=7, loc="upper left")
    for axis in ax:
        axis.grid(alpha=0.3)
    _save_png(fig, a.out)


# --- the layer of each wall -----------------------------------------------------------------------

def walls_args(p):
    p.add_argument("runs", nargs="+", help="run folders of two-species suspensions")
    p.add_argument("--window", type=float, default=50.0, help="strain of the windows tabulated")
    p.add_argument("--out", required=True, help="CSV, a row per run and window (its PNG beside it)")


def walls(a):
    """Which species holds the layer of each wall, and for how long.

    Per run, :func:`hmc.observables.dhat_by_wall`: d̂_s and d̂_f over the capsules in the lower
    and in the upper half of the slit, and their contrast c = d̂_s − d̂_f at each wall
    (positive: the stiff capsules nearer that wall, the paper's segregation), averaged in
    windows of ``--window`` strain with the mean number of each species in each half.  Per run
    (printed and in the sidecar): the integrated autocorrelation time of each wall's c over the
    whole record (:func:`margio.timeseries.tau_int`; a lower bound where the run is not much
    longer), the correlation of the two walls' c (near 0 where the walls' layers change apart,
    near 1 where the box changes as a whole), and the same time of the whole slit's
    d̂_s − d̂_f.  The PNG draws both walls' c(t) of every run, smoothed over a window.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows, per_run, curves = [], {}, []
    for run in a.runs:
        summary = runfolder.read_summary(run)
        if summary is None:
            raise SystemExit(f"walls: {run} has no summary.json (still running?)")
        t, y, sp = runfolder.read_series(Path(run) / runfolder.SERIES)
        H = float(summary["box"][1])
        kinds, d = obs.dhat_by_wall(y, sp, H)
        if list(kinds) != [0, 1]:
            raise SystemExit(f"walls: {run} is not a suspension of two species")
        c = d[:, :, 0] - d[:, :, 1]
        whole = obs.dhat_series(y, sp, H)[1]
        dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
        ok = np.isfinite(c).all(axis=1)
        name = Path(run).name
        stats = {"start": summary.get("start") or "random", "n": summary["n"], "strain": float(t[-1] - t[0]),
                 "tau_lower": ts.tau_int(c[ok, 0]) * dt, "tau_upper": ts.tau_int(c[ok, 1]) * dt,
                 "tau_whole": ts.tau_int(whole[:, 0] - whole[:, 1]) * dt,
                 "walls_correlation": float(np.corrcoef(c[ok, 0], c[ok, 1])[0, 1])}
        per_run[name] = stats
        print(f"{name}: tau of c at the lower wall {stats['tau_lower']:.0f}, upper {stats['tau_upper']:.0f}, "
              f"whole slit {stats['tau_whole']:.0f} strain over {stats['strain']:.0f}; "
              f"correlation of the walls' c {stats['walls_correlation']:+.2f}")
        for lo in np.arange(t[0], t[-1], a.window):
            m = (t >= lo) & (t < lo + a.window)
            row = {"run": name, "start": stats["start"], "n": stats["n"], "strain_lo": float(lo),
                   "strain_hi": float(min(lo + a.window, t[-1]))}
            for h, half in enumerate(("lower", "upper")):
                inside = (y[m] < H / 2) if h == 0 else (y[m] >= H / 2)
                for j, key in enumerate(("s", "f")):
                    row[f"{half}_{key}"] = float(np.nanmean(d[m, h, j]))
                    row[f"{half}_n_{key}"] = float((inside & (sp == j)).sum(axis=1).mean())
                row[f"{half}_c"] = row[f"{half}_s"] - row[f"{half}_f"]
            row["whole_c"] = float((whole[m, 0] - whole[m, 1]).mean())
            rows.append(row)
        curves.append((name, t, c, whole[:, 0] - whole[:, 1], dt))
    write_csv(a.out, rows, details={"runs": [str(r) for r in a.runs], "window": a.window,
                                    "per_run": per_run})
    fig, ax = plt.subplots(len(curves), 1, figsize=(9, 1.9 * len(curves) + 0.6), sharex=True,
                           squeeze=False)
    for axis, (name, t, c, wc, dt) in zip(ax[:, 0], curves):
        k = max(1, int(round(a.window / max(dt, 1e-12))))
        for x, style, label in ((c[:, 0], "-", "lower wall"), (c[:, 1], "-", "upper wall"),
                                (wc, "k:", "whole slit")):
            # a half without one species (NaN) is left out of its window's mean
            ok = np.isfinite(x)
            num = np.convolve(np.where(ok, x, 0.0), np.ones(k), mode="valid")
            den = np.convolve(ok.astype(float), np.ones(k), mode="valid")
            axis.plot(t[k - 1:], num / np.maximum(den, 1), style, lw=1.0, label=label)
        axis.axhline(0.0, color="0.6", lw=0.6)
        axis.set_title(name, fontsize=8)
        axis.set_ylabel(r"$\hat d_s - \hat d_f$", fontsize=8)
        axis.grid(alpha=0.3)
    ax[0, 0].legend(fontsize=7, ncol=3)
    ax[-1, 0].set_xlabel(f"strain (a {a.window:g}-strain running mean)")
    _save_png(fig, a.out)


# --- finite size -----------------------------------------------------------------------------------

def finite_size_args(p):
    p.add_argument("--size", nargs="+", action="append", required=True, metavar=("N", "RUN"),
                   help="a number of capsules N and its runs (seeds of one suspension at that N, the "
                        "box growing in x and z); repeat per N")
    p.add_argument("--until", type=float, default=None,
                   help="leave out every record after this strain (default: all of them)")
    p.add_argument("--bins", type=int, default=12, help="bins of n-hat over the accessible region")
    p.add_argument("--out", required=True, help="CSV, a row per N and species (its PNG beside it)")


def _wall_layer(t, y, sp, H, radii, burn: float) -> dict:
    """:func:`hmc.observables.wall_gaps` of a run, each series with its mean and batch-means error over the
    records after ``burn`` strain."""
    out = {}
    for key, v in obs.wall_gaps(y, sp, H, radii).items():
        x = v[t >= t[0] + burn]
        nb, _ = ts.n_batches_for(x.size, ts.tau_int(x))
        mean, err = ts.batch_means(x, nb)
        out[key] = (v, float(mean), float(err))
    return out


def finite_size(a):
    """One suspension at several N, its box growing in x and z (φ_v and H fixed): d̂, the wall
    layer and the relaxation time against N.

    Per N (``--size N RUN...``, the seeds at that N): :func:`hmc.suspension_runs.suspension_statistics`
    of its runs (d̂ with the slow-mode error bounded below by the seeds' scatter, the capsules'
    correlation time ``tau_capsule`` (median over the capsules and seeds), the layer memory and
    its limit 3/√N, the slow-mode blocks, whether the error is reliable) and n̂ at the walls (the
    mean of its first and last bins); the wall layer over each run's stationary window (after
    its MSER burn-in), averaged over the seeds with their batch-means errors, as the
    :data:`hmc.observables.WALL_QUANTILE` quantile of the capsules' gaps to their nearer wall (``wall_gap_q``)
    and as the physics proxy, the smallest gap (``wall_gap_min``, which falls with N as an
    extreme of more capsules); and the
    exponential relaxation of d̂_α(t) from each run's start (:func:`hmc.suspension_runs.relaxation_fit`:
    every run's τ, whether its fit is resolved, and the mean τ of the resolved fits).  The box's periods come from :func:`bie.scenes.suspension.mixture_box`.
    The PNG draws d̂_α(t), n̂_α(y) and the quantile wall gap (t) of every N.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from bie.scenes.suspension import mixture_box

    rows, drawn = [], []
    for size, *runs in a.size:
        if not runs:
            raise SystemExit(f"finite-size: --size {size} names no run")
        n = int(size)
        cfg = runfolder.run_record(runs[0])[1]
        cfg = cfg.get("config", cfg)
        conf = float(cfg.get("confinement", 0.197))
        H = slit_width(conf)
        radii = [float(r) for r in cfg.get("radii", [1.0, 1.0])]
        st = sruns.suspension_statistics(runs, H, n_bins=a.bins, until=a.until)
        lx, lz = mixture_box(n, float(cfg["xf"]), float(cfg["phi"]), conf, float(cfg.get("aspect", 1.0)),
                             radii).periods
        layers, relax = [], {}
        for folder, burn in zip(runs, st["burn_strain"]):
            t, y, sp = runfolder.read_series(Path(folder) / "series.csv")
            if int(sp.size) != n:
                raise SystemExit(f"finite-size: {folder} has {sp.size} capsules, not {n}")
            if a.until is not None:
                keep = t <= a.until + 1e-9
                t, y = t[keep], y[keep]
            wall = _wall_layer(t, y, sp, H, radii, burn)
            layers.append([wall["min"][1], wall["min"][2], wall["q"][1], wall["q"][2]])
            layer = wall["q"][0]
            kinds, dhat_t = obs.dhat_series(y, sp, H)
            for i, k in enumerate(kinds):
                relax.setdefault(SPECIES_KEY[k], []).append(sruns.relaxation_fit(t, dhat_t[:, i]))
            drawn.append((n, Path(folder).name, t, kinds, dhat_t, layer))
        wl = np.array(layers)
        for i, key in enumerate(st["species"]):
            fits = relax[key]
            taus = [f["tau"] for f in fits if f["tau"] is not None]
            # an unresolved fit (no relaxation within the record) has no time to average
            resolved = [f["tau"] for f in fits if f["tau"] is not None and f["resolved"]]
            nh = st["nhat"][key]
            rows.append({
                "n": n, "species": key, "seeds": st["seeds"], "lx": lx, "lz": lz, "H": H,
                "strain": " ".join(f"{x:g}" for x in st["strain"]),
                "dhat": st["dhat"][key], "dhat_err": st["dhat_err"][key],
                "dhat_err_scatter": st["dhat_err_scatter"][key] if st["seeds"] > 1 else "",
                "dhat_seeds": " ".join(f"{x:.4f}" for x in st["dhat_seeds"][key]),
                "error_reliable": st["error_reliable"],
                "burn_strain": " ".join(f"{x:g}" for x in st["burn_strain"]),
                "tau_capsule": float(np.median([c[i] for c in st["tau_capsule_strain"]])),
                "layer_blocks": " ".join(str(b[i]) for b in st["layer_blocks"]),
                "capsule_memory": float(np.mean(st["capsule_memory"])),
                "memory_limit": st["memory_limit"][0],
                "nhat_wall": 0.5 * (nh[0] + nh[-1]),
                "wall_gap_q": float(wl[:, 2].mean()),
                "wall_gap_q_err": float(np.sqrt((wl[:, 3] ** 2).sum()) / len(wl)),
                "wall_gap_min": float(wl[:, 0].mean()),
                "wall_gap_min_err": float(np.sqrt((wl[:, 1] ** 2).sum()) / len(wl)),
                "tau_relax": float(np.mean(resolved)) if resolved else "",
                "tau_relax_runs": " ".join(f"{x:.1f}" for x in taus),
                "relax_resolved": all(f["resolved"] for f in fits),
                "relax_resolved_runs": " ".join(str(bool(f["resolved"])) for f in fits if f["tau"] is not None),
            })
            print(f"N {n:3d} ({st['seeds']} seed{'s' if st['seeds'] > 1 else ''}, box {lx:.1f} x {lz:.1f} a) "
                  f"{key}: d-hat {st['dhat'][key]:.4f} +- {st['dhat_err'][key]:.4f}, wall gap "
                  f"(quantile {obs.WALL_QUANTILE:g}) {rows[-1]['wall_gap_q']:.3f} +- {rows[-1]['wall_gap_q_err']:.3f}, "
                  f"smallest {rows[-1]['wall_gap_min']:.3f}, n-hat at the walls "
                  f"{rows[-1]['nhat_wall']:.3f}, relaxation tau {rows[-1]['tau_relax_runs']}, capsule tau "
                  f"{rows[-1]['tau_capsule']:.1f}, memory {rows[-1]['capsule_memory']:.2f} "
                  f"(limit {rows[-1]['memory_limit']:.2f})")
        nh_y = np.array(st["nhat"]["y"]) / H
        drawn.append((n, None, nh_y, st["species"], st["nhat"], None))
    write_csv(a.out, rows, details={"sizes": {s[0]: s[1:] for s in a.size}, "until": a.until})
    fig, ax = plt.subplots(1, 3, figsize=(15, 4))
    sizes = sorted({d[0] for d in drawn})
    colour = {n: plt.get_cmap("viridis")(i / max(1, len(sizes) - 1)) for i, n in enumerate(sizes)}
    styles = {"s": "-", "f": "--"}
    for n, name, x, kinds, d, layer in drawn:
        if name is None:   # n-hat of the N's seeds combined
            for key in kinds:
                ax[1].errorbar(x, d[key], yerr=d[key + "_err"], color=colour[n], ls=styles[key],
                               lw=1, capsize=2, label=f"N {n} {key}")
            continue
        for i, k in enumerate(kinds):
            key = SPECIES_KEY[k]
            ax[0].plot(x, d[:, i], color=colour[n], ls=styles[key], lw=0.8, label=f"N {n} {key} ({name})")
        ax[2].plot(x, layer, color=colour[n], lw=0.6, label=f"N {n} ({name})")
    ax[0].set(xlabel="strain", ylabel=r"$\hat d_\alpha(t)$", title="d-hat by N")
    ax[1].set(xlabel="y/H", ylabel=r"$\hat n_\alpha$", title="n-hat over the stationary windows")
    ax[2].set(xlabel="strain", ylabel=f"capsules' wall gap, quantile {obs.WALL_QUANTILE:g} / a", title="wall layer")
    for axis in ax:
        axis.grid(alpha=0.3)
        axis.legend(fontsize=6)
    _save_png(fig, a.out)


# --- single-run errors against the seeds' scatter ---------------------------------------------

#: the d-hat errors of one run that ``seed-errors`` tests: slow-mode, batch means, capsules'
ESTIMATORS = {"slow_mode": "dhat_err", "batch": "dhat_err_batch", "capsules": "dhat_err_capsules"}


def seed_errors_args(p):
    p.add_argument("--point", nargs="+", action="append", required=True, metavar=("NAME", "RUN"),
                   help="a point's name (NAME:STRAIN takes its records up to STRAIN) and its seeds' "
                        "runs (two or more); repeat per point")
    p.add_argument("--out", required=True, help="CSV: a row per point and species, then the pooled rows")


def _chi2_range(dof: int) -> dict:
    """The central 68 % range of chi²/dof for ``dof`` degrees of freedom (honest errors)."""
    from scipy import stats as sps

    return {"chi2dof_68_lo": float(sps.chi2.ppf(0.16, dof)) / dof, "chi2dof_68_hi": float(sps.chi2.ppf(0.84, dof)) / dof}


def seed_errors(a):
    """Each single-run d̂ error against the scatter of independent seeds of the same point.

    Every run goes through :func:`hmc.suspension_runs.suspension_statistics` alone; for each
    point, species and estimator (``ESTIMATORS``: the slow-mode error, batch means, the
    capsules' error) the seeds' d̂ give chi²/dof = Σ w_i (d_i − d̄_w)² / (n − 1) with
    w_i = 1/σ_i² and d̄_w their weighted mean.  An estimator that states its run's error
    honestly gives chi²/dof ≈ 1 (the CSV gives its 68 % range for the row's dof; the last row
    pools the points: Σ chi² / Σ dof); below 1 the estimator overstates, above 1 it understates
    the error, by about sqrt(chi²/dof) (the pooled row's ``err_*``).
    """
    rows, pooled = [], {k: [0.0, 0] for k in ESTIMATORS}
    for name, *runs in a.point:
        if len(runs) < 2:
            raise SystemExit(f"seed-errors: point {name} needs two or more seeds, got {len(runs)}")
        label, _, until = name.partition(":")
        until = float(until) if until else None
        cfg = runfolder.run_record(runs[0])[1]
        H = slit_width(float(cfg.get("config", cfg).get("confinement", 0.197)))
        per = [sruns.suspension_statistics([r], H, until=until) for r in runs]
        for sp in per[0]["dhat"]:
            d = np.array([st["dhat"][sp] for st in per])
            row = {"point": label, "species": sp, "seeds": len(d), "until": until or "",
                   "dhat_seeds": " ".join(f"{x:.5f}" for x in d), "sd_seeds": float(d.std(ddof=1))}
            for est, key in ESTIMATORS.items():
                e = np.array([st[key][sp] for st in per])
                w = 1.0 / e**2
                chi2 = float((w * (d - (w * d).sum() / w.sum()) ** 2).sum())
                row[f"err_{est}"] = float(e.mean())
                row[f"chi2dof_{est}"] = chi2 / (len(d) - 1)
                pooled[est][0] += chi2
                pooled[est][1] += len(d) - 1
            row.update(_chi2_range(len(d) - 1))
            rows.append(row)
    dof = pooled["batch"][1]
    row = {"point": "pooled", "species": "all", "seeds": dof, "until": "", "dhat_seeds": "", "sd_seeds": ""}
    for est, (chi2, _) in pooled.items():
        row[f"err_{est}"] = math.sqrt(chi2 / dof)  # about the true error over the stated one
        row[f"chi2dof_{est}"] = chi2 / dof
    row.update(_chi2_range(dof))
    rows.append(row)
    for est in ESTIMATORS:
        print(f"{est:10s} pooled chi2/dof {row[f'chi2dof_{est}']:.3g} over {dof} dof (68 % of honest errors: "
              f"{row['chi2dof_68_lo']:.2f}-{row['chi2dof_68_hi']:.2f}): true/stated error about "
              f"{row[f'err_{est}']:.2g}")
    write_csv(a.out, rows, details={"points": {n[0]: n[1:] for n in a.point},
                                    "pooled_err_column": "sqrt(pooled chi2/dof): about the true error over "
                                                         "the stated one (>1: stated too small)"})


# --- multirate ------------------------------------------------------------------------------------

def multirate_args(p):
    p.add_argument("--run", type=Path, default=Path("data/suspension/phi12_xf0.5_n24_nsub2_r0.25_strat_s2"),
                   help="a run folder whose checkpoint is continued (a developed suspension)")
    p.add_argument("--strain", type=float, default=2.0,
                   help="strain each variant is continued by (0: the pair collision only)")
    p.add_argument("--scheme", default="rkc4")
    p.add_argument("--dt-factor", type=float, default=0.75)
    p.add_argument("--collision-nsub", type=int, default=2,
                   help="mesh of the pair collision in the run's slit (0: no collision)")
    p.add_argument("--collision-x0", type=float, default=2.5, help="the pair's start and end |x|")
    p.add_argument("--held", nargs="+", default=["all"], choices=[k for k in HELD_VARIANTS if k],
                   help="what of the global part each held variant holds over a step (beside every "
                        "stage and its half-dt reference)")
    p.add_argument("--out", type=Path, default=OUT / "multirate.csv")
    p.add_argument("--collision-out", type=Path, default=OUT / "multirate_collision.csv")


#: the variants of ``multirate``: what of the slit's global part is held over a step (None: none)
HELD_VARIANTS = {None: "global every stage", "all": "global once per step",
                 "far": "far part once per step", "others": "all but the own surface once per step",
                 "others_constant": "all but the own surface, held constant"}


def _hold(green, held) -> None:
    """Put the slit ``green`` on a ``HELD_VARIANTS`` key: "others_constant" is the "others"
    hold without its extrapolation in time (what the extrapolation is worth)."""
    green.hold("others" if held == "others_constant" else held)
    if held == "others_constant":
        green.extrapolate = False


def _slit_collision(cfg: dict, nsub: int, x0: float, scheme: str, dt_factor: float, held) -> dict:
    """A Ca_s-Ca_f pair (offset a) colliding at the centre of the run's slit box, with the global
    part (or its far part) once per step (``held``: a key of ``HELD_VARIANTS``) or at every
    stage: its Δ and cost."""
    from bie.scenes.collide import CollideConfig
    from bie.scenes.suspension import suspension_box
    from bie.slit import PeriodicSlit

    box = suspension_box(cfg["n"], cfg["phi"], cfg["confinement"], cfg.get("aspect", 1.0))
    green = PeriodicSlit(box.lx, box.height, box.lz, tol=cfg["slit_tol"])
    _hold(green, held)
    wall = time.perf_counter()
    d = run(CollideConfig(ca=tuple(cfg["ca"]), offset=1.0, nsub=nsub, x0=x0, x_end=x0, green=green,
                          y_center=box.height / 2, symmetric=False, scheme=scheme, dt_factor=dt_factor))
    return {"variant": HELD_VARIANTS[held], "scheme": scheme, "dt_factor": dt_factor, "nsub": nsub, "ca": " ".join(f"{c:g}" for c in cfg["ca"]),
            "box": f"{box.lx:.4g} x {box.height:.4g} x {box.lz:.4g}", "x0": x0, "steps": d["steps"],
            "wall_s": time.perf_counter() - wall, "Delta_1": d["Delta"][0], "Delta_2": d["Delta"][1]}


def _dhat_stats(heights, species, H) -> dict:
    """Each species' mean d-hat over records of centre heights (records × capsules) and its
    batch-means error ("" with fewer than 8 records).  The batch-means error of one run is
    below the scatter of seeds (``seed-errors``): a pull in it overstates a difference."""
    kinds = np.unique(species)
    stats = {f"dhat_{SPECIES_KEY[k]}_{q}": "" for k in kinds for q in ("mean", "err")}
    if len(heights) >= 8:
        _, dh = obs.dhat_series(np.asarray(heights), np.asarray(species), H)
        for q, k in enumerate(kinds):
            m, e = ts.batch_means(dh[:, q], ts.n_batches_for(dh.shape[0], ts.tau_int(dh[:, q]))[0])
            stats.update({f"dhat_{SPECIES_KEY[k]}_mean": float(m), f"dhat_{SPECIES_KEY[k]}_err": float(e)})
    return stats


def _continue_held(ckpt: Path, strain: float, scheme: str, dt_factor: float, held):
    """The checkpointed suspension continued by ``strain``, with the global part (or its far
    part) once per step (``held``: a key of ``HELD_VARIANTS``) or at every stage: (row, final
    node positions, species)."""
    cfg = checkpoint_meta(ckpt)["config"]
    scene, box, species = checkpoint_scene(ckpt)
    _hold(scene.green, held)
    solver = Solver(scene, scheme=scheme, dt_policy=dt_policy(None, dt_factor))
    solver.restore(ckpt)
    solver.volume_error_max[:] = 0.0           # the largest volume error of this continuation
    scene.green.timings = dict.fromkeys(scene.green.timings, 0.0)
    t0, steps0 = solver.t, solver.steps
    heights = []
    solver.add_task(lambda s: heights.append([x[:, 1].mean() for x in s.positions()]), 0.5)
    wall = time.perf_counter()
    solver.evolve(t0 + strain)
    wall = time.perf_counter() - wall
    stats = _dhat_stats(np.array(heights), np.asarray(species), slit_width(cfg["confinement"]))
    n = len(scene.capsules)
    total = sum(scene.green.timings.values())
    row = {"variant": HELD_VARIANTS[held], "scheme": scheme, "dt_factor": dt_factor, "n": n, "from_strain": t0, "strain": solver.t - t0,
           "steps": solver.steps - steps0, "wall_s": wall,
           "capsule_strain_per_hour": n * (solver.t - t0) / wall * 3600,
           "volume_error_max": float(np.max(solver.volume_error_max)),
           **stats, **{f"share_{k}": v / total for k, v in scene.green.timings.items()},
           "threads": numba.get_num_threads()}
    return row, solver.positions(), np.asarray(species)


def multirate(a):
    """The global part of the slit once per step against at every stage: capsule-strain per
    hour and the error, each continued from the same checkpoint by the same strain, beside the
    reference of every stage at half the dt factor (the time step's own error); then a pair
    collision in the run's slit, the same three ways (Δ is not chaotic: a deterministic check)."""
    ckpt = a.run / runfolder.CHECKPOINT
    H = slit_width(checkpoint_meta(ckpt)["config"]["confinement"])
    variants = [(None, a.dt_factor), *((h, a.dt_factor) for h in a.held), (None, 0.5 * a.dt_factor)]
    if a.strain > 0:
        for h in a.held:
            _continue_held(ckpt, 0.05, a.scheme, a.dt_factor, h)        # compile and warm the caches
        results = [_continue_held(ckpt, a.strain, a.scheme, f, held) for held, f in variants]
        ref = results[-1][1]
        rows = []
        for row, xs, species in results:
            c = np.array([x.mean(axis=0) for x in xs])
            cref = np.array([x.mean(axis=0) for x in ref])
            node = np.concatenate([np.linalg.norm(x - r, axis=1) for x, r in zip(xs, ref)])
            kinds, dh = obs.dhat_series(c[None, :, 1], species, H)
            _, dref = obs.dhat_series(cref[None, :, 1], species, H)
            row.update(node_rms_vs_half_dt=float(np.sqrt(np.mean(node ** 2))),
                       centroid_max_vs_half_dt=float(np.linalg.norm(c - cref, axis=1).max()),
                       dhat_max_vs_half_dt=float(np.abs(dh - dref).max()))
            rows.append(row)
            print(f"{row['variant']:24s} dt factor {row['dt_factor']:.3g}: {row['capsule_strain_per_hour']:7.0f} "
                  f"capsule-strain/h, {row['steps']} steps, volume error {row['volume_error_max']:.2e}, "
                  f"node rms {row['node_rms_vs_half_dt']:.2e} and centroid max {row['centroid_max_vs_half_dt']:.2e} "
                  "from half dt" + "".join(f"; d-hat {k[5]} {row[k]:.4f} ± {row[k.replace('mean', 'err')]:.4f}"
                                           for k in row if k.endswith("_mean") and row[k] != ""))
        for row in rows[1:-1]:
            print(f"{row['variant']} / every stage: "
                  f"{row['capsule_strain_per_hour'] / rows[0]['capsule_strain_per_hour']:.2f}x")
        write_csv(a.out, rows)
    if a.collision_nsub:
        # the deterministic check: a pair collision's Δ in the same slit, against half the dt factor
        cfg = checkpoint_meta(ckpt)["config"]
        pair = [_slit_collision(cfg, a.collision_nsub, a.collision_x0, a.scheme, f, held) for held, f in variants]
        for row in pair:
            for k in (1, 2):
                row[f"Delta_{k}_vs_half_dt"] = row[f"Delta_{k}"] - pair[-1][f"Delta_{k}"]
            print(f"pair collision, {row['variant']:24s} dt factor {row['dt_factor']:.3g}: Δ {row['Delta_1']:.6f} "
                  f"{row['Delta_2']:.6f}, from half dt {row['Delta_1_vs_half_dt']:+.2e} {row['Delta_2_vs_half_dt']:+.2e}")
        write_csv(a.collision_out, pair)


# --- engine ------------------------------------------------------------------------------------

def engine_args(p):
    p.add_argument("--baseline", type=Path, required=True,
                   help="a source tree of the code to compare with (e.g. `git worktree add "
                        "../base REV`); its `python -m bie suspension` runs the baseline rows")
    p.add_argument("--run", type=Path, default=Path("data/suspension/phi12_xf0.5_n24_nsub2_r0.25_strat_s2"),
                   help="a developed suspension whose checkpoint every variant continues")
    p.add_argument("--strain", type=float, default=50.0, help="strain of the run's continuation")
    p.add_argument("--large-n", type=int, default=96,
                   help="N of the second case: the run's suspension with N capsules (0: none)")
    p.add_argument("--large-from", type=float, default=2.0,
                   help="strain the large case is first run to from its start (this code, every "
                        "stage, not timed), past the start ramp")
    p.add_argument("--large-strain", type=float, default=2.0, help="strain of the large case's continuation")
    p.add_argument("--scheme", default="rkc4")
    p.add_argument("--dt-factor", type=float, default=0.75)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--collision-nsub", type=int, default=2,
                   help="mesh of the pair collision in the run's slit (0: none)")
    p.add_argument("--collision-x0", type=float, default=2.5)
    p.add_argument("--order", choices=("forward", "reverse"), default="forward",
                   help="the order in which each case runs its variants (reverse: the held "
                        "variants first, the baseline last): a machine whose speed drifts "
                        "within the batch favours the later ones, so two batches in opposite "
                        "orders bracket the ratios")
    p.add_argument("--work", type=Path, default=None,
                   help="folder of the runs' copies (default: a temporary one, removed)")
    p.add_argument("--out", type=Path, default=OUT / "engine.csv")
    p.add_argument("--collision-out", type=Path, default=OUT / "engine_collision.csv")


#: the variants of ``engine``: (name, which tree, --multirate)
ENGINE_VARIANTS = (("baseline", "baseline", "off"), ("this code, every stage", "this", "off"),
                   ("this code, far part held", "this", "far"),
                   ("this code, all but the own surface held", "this", "others"))


def suspension_cli_args(cfg: dict) -> list[str]:
    """The ``python -m bie suspension`` options of a checkpoint's configuration (what a resume
    must share with it), without --strain, --out and the stepping options."""
    rep = cfg.get("repulsion") or (0.1, 0.0)
    args = ["--ca", *map(str, cfg["ca"]), "--xf", str(cfg["xf"]), "--phi", str(cfg["phi"]),
            "--n", str(cfg["n"]), "--confinement", str(cfg["confinement"]), "--nsub", str(cfg["nsub"]),
            "--seed", str(cfg["seed"]), "--start", cfg.get("start", "random"),
            "--bending", str(cfg["bending"]), "--slit-tol", str(cfg["slit_tol"]),
            "--repulsion", str(rep[0]), str(rep[1])]
    if list(cfg.get("radii", [1.0, 1.0])) != [1.0, 1.0]:
        args += ["--radii", *map(str, cfg["radii"])]
    if cfg.get("aspect", 1.0) != 1.0:
        args += ["--aspect", str(cfg["aspect"])]
    return args


def _cli_suspension(tree: Path, args: list[str], threads: int) -> None:
    """``python -m bie suspension ARGS`` run by the code of ``tree`` (a failure raises, its
    stderr's end in the message)."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "PYTHONPATH": str(tree.resolve()), "NUMBA_NUM_THREADS": str(threads)}
    r = subprocess.run([sys.executable, "-m", "bie", "suspension", *args, "--threads", str(threads),
                        "--quiet"], cwd=tree, env=env, capture_output=True, text=True)
    if r.returncode:
        raise RuntimeError(f"bie suspension in {tree} failed (rc {r.returncode}): {r.stderr[-2000:]}")


def _large_state(cfg: dict, a, folder: Path, threads: int) -> Path:
    """The engine's large case: the run's suspension (``cfg``) with ``a.large_n`` capsules, run
    by this tree's CLI from its start to ``a.large_from`` into ``folder``; its checkpoint."""
    print(f"the N {a.large_n} state: this code from its start to strain {a.large_from:g}", flush=True)
    _cli_suspension(Path(__file__).resolve().parents[1],
                    [*suspension_cli_args({**cfg, "n": a.large_n}), "--strain", str(a.large_from),
                     "--out", str(folder), "--scheme", a.scheme, "--dt-factor", str(a.dt_factor)], threads)
    return folder / runfolder.CHECKPOINT


def _engine_row(case: str, name: str, tree: Path, source: Path, dest: Path, strain: float,
                a, multirate: str) -> dict:
    """One variant: the run ``source`` copied to ``dest`` and continued by ``strain`` with the
    code of ``tree``; its cost, volume error and d-hat from the copy's summary and series."""
    import shutil

    shutil.copytree(source, dest)
    start = checkpoint_meta(source / runfolder.CHECKPOINT)
    cfg, t0 = start["config"], float(start["t"])
    args = [*suspension_cli_args(cfg), "--strain", f"{t0 + strain:.10g}", "--resume", "--out", str(dest),
            "--scheme", a.scheme, "--dt-factor", str(a.dt_factor)]
    if multirate != "off":
        args += ["--multirate", multirate]
    _cli_suspension(tree, args, a.threads)
    with open(dest / "summary.json") as fh:
        summ = json.load(fh)
    sess = summ["sessions"][-1]
    records, y, species = runfolder.read_series(dest / "series.csv")
    heights = y[records > t0 + 1e-9]
    steps = int(summ["steps"]) - int(start["steps"])
    # where the session's time went (the slit's parts and the rest: membrane, repulsion, checks)
    parts = summ.get("session_time_parts_s") or {}
    total = sum(parts.values()) or 1.0
    n = int(cfg["n"])
    return {"case": case, "variant": name, "code": source_commit(tree), "n": n, "multirate": multirate,
            "scheme": a.scheme, "dt_factor": a.dt_factor, "threads": a.threads, "from_strain": t0,
            "strain": float(sess["strain_end"]) - t0, "steps": steps, "wall_s": float(sess["wall_s"]),
            "capsule_strain_per_hour": n * (float(sess["strain_end"]) - t0) / float(sess["wall_s"]) * 3600,
            "ms_per_capsule_step": 1e3 * float(sess["wall_s"]) / (steps * n),
            "volume_error_end": float(np.max(np.abs(summ["volume_error"]))),
            **_dhat_stats(heights, species, slit_width(cfg["confinement"])),
            **{f"share_{k}": v / total for k, v in parts.items()}}


def engine(a):
    """The suspension engine against a baseline tree, in one batch: capsule-strain per hour at
    the run's N and at ``--large-n``, each continued from the same state by every variant
    (the baseline's code, this code at every stage, this code with the far part held and with
    all but the own surface held), with the
    accuracy columns: the volume error at the end, each species' d-hat over the continuation
    and its pull from the baseline's (in batch-means errors, which understate a run's error),
    and a pair collision's Δ in the run's slit against rk2 at dt factor 0.25 at every stage."""
    import shutil

    this = Path(__file__).resolve().parents[1]
    trees = {"baseline": a.baseline, "this": this}
    if not (a.baseline / "bie" / "__init__.py").is_file():
        raise SystemExit(f"--baseline {a.baseline}: not a source tree of this project (no bie/)")
    work = Path(tempfile.mkdtemp(prefix="engine-")) if a.work is None else a.work
    work.mkdir(parents=True, exist_ok=True)
    work = work.resolve()
    rows = []
    try:
        # each variant once briefly, untimed: its tree's numba cache compiled and loaded
        for name, tree, multirate in ENGINE_VARIANTS:
            _engine_row("warm-up", name, trees[tree], a.run, work / f"warm_{tree}_{multirate}", 0.05, a,
                        multirate)
        cases = [(f"N {checkpoint_meta(a.run / runfolder.CHECKPOINT)['config']['n']}", a.run, a.strain)]
        if a.large_n:
            cfg = checkpoint_meta(a.run / runfolder.CHECKPOINT)["config"]
            big = _large_state(cfg, a, work / f"start_n{a.large_n}", a.threads).parent
            cases.append((f"N {a.large_n}", big, a.large_strain))
        order = ENGINE_VARIANTS if a.order == "forward" else ENGINE_VARIANTS[::-1]
        for case, source, strain in cases:
            for name, tree, multirate in order:
                dest = work / f"{case.replace(' ', '')}_{name.replace(' ', '_').replace(',', '')}"
                row = _engine_row(case, name, trees[tree], source, dest, strain, a, multirate)
                rows.append(row)
                print(f"{case}, {name:26s} ({row['code']}): {row['capsule_strain_per_hour']:7.0f} capsule-strain/h, "
                      f"{row['ms_per_capsule_step']:.2f} ms a capsule-step, volume error {row['volume_error_end']:.1e}"
                      + "".join(f"; d-hat {k[5]} {row[k]:.4f} ± {row[k.replace('mean', 'err')]:.4f}"
                                for k in row if k.endswith("_mean") and row[k] != ""))
    finally:
        if a.work is None:
            shutil.rmtree(work, ignore_errors=True)
    base = {r["case"]: r for r in rows if r["variant"] == "baseline"}
    first = {r["variant"]: r for r in rows if r["case"] == rows[0]["case"]}
    for r in rows:
        b = base[r["case"]]
        r["speedup"] = r["capsule_strain_per_hour"] / b["capsule_strain_per_hour"]
        r["cost_per_capsule_vs_first_case"] = r["ms_per_capsule_step"] / first[r["variant"]]["ms_per_capsule_step"]
        for k in [k for k in r if k.startswith("dhat_") and k.endswith("_mean")]:
            e = k.replace("mean", "err")
            ok = r[k] != "" and b.get(k, "") != "" and r is not b
            r[k.replace("mean", "pull")] = ((r[k] - b[k]) / math.hypot(r[e], b[e])) if ok else ""
        print(f"{r['case']}, {r['variant']:26s}: {r['speedup']:.2f}x the baseline; cost a capsule-step "
              f"{r['cost_per_capsule_vs_first_case']:.2f}x its {rows[0]['case']}")
    write_csv(a.out, rows)
    if a.collision_nsub:
        cfg = checkpoint_meta(a.run / runfolder.CHECKPOINT)["config"]
        pairs = [_slit_collision(cfg, a.collision_nsub, a.collision_x0, "rk2", 0.25, None),
                 _slit_collision(cfg, a.collision_nsub, a.collision_x0, a.scheme, a.dt_factor, None),
                 _slit_collision(cfg, a.collision_nsub, a.collision_x0, a.scheme, a.dt_factor, "far"),
                 _slit_collision(cfg, a.collision_nsub, a.collision_x0, a.scheme, a.dt_factor, "others")]
        for row in pairs:
            for k in (1, 2):
                row[f"Delta_{k}_vs_rk2_0.25"] = row[f"Delta_{k}"] - pairs[0][f"Delta_{k}"]
            print(f"pair collision, {row['variant']:24s} {row['scheme']} {row['dt_factor']:.3g}: Δ {row['Delta_1']:.6f} "
                  f"{row['Delta_2']:.6f}, from rk2 0.25 {row['Delta_1_vs_rk2_0.25']:+.2e} {row['Delta_2_vs_rk2_0.25']:+.2e}")
        write_csv(a.collision_out, pairs)


# --- alternate ---------------------------------------------------------------------------------

def alternate_args(p):
    p.add_argument("--run", type=Path, default=Path("data/suspension/phi12_xf0.5_n24_nsub2_r0.25_strat_s2"),
                   help="a developed suspension whose checkpoint is the first case")
    p.add_argument("--large-n", type=int, default=96,
                   help="N of the second case: the run's suspension with N capsules, run from its "
                        "start to --large-from at every stage first (0: none)")
    p.add_argument("--large-from", type=float, default=2.0)
    p.add_argument("--held", nargs="+", default=["others", "far"], choices=[k for k in HELD_VARIANTS if k])
    p.add_argument("--rounds", type=int, default=6, help="rounds of every (case, variant) in turn")
    p.add_argument("--steps", type=int, default=4, help="time steps of each in a round")
    p.add_argument("--scheme", default="rkc4")
    p.add_argument("--dt-factor", type=float, default=0.75)
    p.add_argument("--out", type=Path, default=OUT / "alternate.csv")


def alternate(a):
    """The held variants against every stage, in one process and in turns: every (case,
    variant) advances its own solver by ``--steps`` steps in each of ``--rounds`` rounds, so a
    machine whose speed drifts over the batch slows them all alike.  Per (case, variant): the
    median ms a capsule-step over the rounds and its range; the ratio to every stage in the
    same case; the cost a capsule-step against the first case's (linear in N: 1)."""
    ckpt = a.run / runfolder.CHECKPOINT
    cfg = checkpoint_meta(ckpt)["config"]
    variants = [None, *a.held]
    solvers = {}
    with tempfile.TemporaryDirectory(prefix="alternate-") as work:
        cases = [(f"N {cfg['n']}", ckpt)]
        if a.large_n:
            cases.append((f"N {a.large_n}", _large_state(cfg, a, Path(work) / "large",
                                                         numba.get_num_threads())))
        for case, path in cases:
            for held in variants:
                scene, _, _ = checkpoint_scene(path)
                _hold(scene.green, held)
                s = Solver(scene, scheme=a.scheme, dt_policy=dt_policy(None, a.dt_factor))
                s.restore(path)
                solvers[(case, held)] = s
    for s in solvers.values():
        for _ in range(2):          # compiled, the held variants' history begun
            s.step()
    times = {k: [] for k in solvers}
    for r in range(a.rounds):
        for key, s in solvers.items():
            wall = time.perf_counter()
            for _ in range(a.steps):
                s.step()
            times[key].append((time.perf_counter() - wall) / (a.steps * len(s.capsules)) * 1e3)
        print(f"round {r + 1}/{a.rounds}: " + ", ".join(f"{k[0]} {HELD_VARIANTS[k[1]]} {v[-1]:.2f}"
                                                        for k, v in times.items()), flush=True)
    med = {k: float(np.median(v)) for k, v in times.items()}
    first = f"N {cfg['n']}"
    rows = []
    for (case, held), v in times.items():
        rows.append({"case": case, "variant": HELD_VARIANTS[held], "n": len(solvers[(case, held)].capsules),
                     "rounds": a.rounds, "steps_a_round": a.steps, "ms_per_capsule_step": med[(case, held)],
                     "ms_min": min(v), "ms_max": max(v),
                     "speedup_vs_every_stage": med[(case, None)] / med[(case, held)],
                     "cost_per_capsule_vs_first_case": med[(case, held)] / med[(first, held)],
                     "volume_error_max": float(np.max(solvers[(case, held)].volume_error_max)),
                     "threads": numba.get_num_threads()})
        r = rows[-1]
        print(f"{case}, {r['variant']:40s}: {r['ms_per_capsule_step']:.2f} ms a capsule-step "
              f"({r['ms_min']:.2f}-{r['ms_max']:.2f}), {r['speedup_vs_every_stage']:.2f}x every stage, "
              f"{r['cost_per_capsule_vs_first_case']:.2f}x its {first}")
    write_csv(a.out, rows)


#: name → (arguments, command, one line of help)
COMMANDS = {
    "speed": (speed_args, speed, "strain per hour, ms per evaluation, shares, memory"),
    "dt": (dt_args, dt, "a resumed run by dt factor and scheme: cost, volume error, trajectories"),
    "start-volume": (start_volume_args, start_volume,
                     "the volume error of rest spheres leaving their start, with the ramp"),
    "fold-remedies": (fold_remedies_args, fold_remedies,
                      "a checkpoint continued with one remedy at a time: does a capsule fold?"),
    "physics": (physics_args, physics, "d̂(t), n̂(y), relaxation, wall layer of runs (+ model, figure)"),
    "starts": (starts_args, starts, "d̂(t) of one suspension from several starts, in windows (+ figure)"),
    "walls": (walls_args, walls, "which species holds each wall's layer, and for how long"),
    "folds": (folds_args, folds, "where and when the capsules of runs fold: their species, contact, r and D"),
    "finite-size": (finite_size_args, finite_size,
                    "one suspension at several N: d̂, wall layer, relaxation against N (+ figure)"),
    "seed-errors": (seed_errors_args, seed_errors,
                    "each single-run d̂ error against the scatter of independent seeds (chi²/dof)"),
    "alternate": (alternate_args, alternate,
                  "the held variants against every stage in turns in one process (drift-fair)"),
    "multirate": (multirate_args, multirate,
                  "the slit's global field once per step against every stage: speed and error"),
    "engine": (engine_args, engine,
               "capsule-strain/h of this code against a baseline tree at two N, with the accuracy"),
}
