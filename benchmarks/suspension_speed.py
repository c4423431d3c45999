"""Speed of the suspension run: strain units per hour, where the time goes, memory.

    python benchmarks/suspension_speed.py [--n 24] [--nsub 1 2] [--dt-factor 0.5 1.0]
        [--strain 1.0] [--threads 2] [--slit-tol 1e-4] [--out results/benchmarks/suspension_speed.csv]

For each (nsub, dt factor) a φ_v = 0.12, X_f = 0.5 suspension (Ca 0.2/0.5, 2a/H = 0.197,
seed 1) runs ``--strain`` strain units after a short warm-up run (JIT compilation and the
first FFT plans are not counted), through :func:`bie.scenes.suspension.run_suspension`
itself (records every 0.5, checkpoint at the end).  Reports strain units per hour, ms per
velocity evaluation (two per rk2 step), the shares of the slit's parts
(``session_time_parts_s``: local sum, spreading, wall data, grid solve, gather, own-surface,
wall-image and near-pair corrections, other) and the process's peak resident memory.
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
from __future__ import annotations

import argparse
import resource
import tempfile
import time
from pathlib import Path

import numba
from _common import resume_copy, scheme_factor, write_csv

from bie import schemes
from bie.scenes.suspension import run_suspension
from margio.files import source_commit


def one(n, nsub, f, strain, tmp, slit_tol=1e-4):
    run_suspension((0.2, 0.5), 0.5, 0.12, n, 0.02, Path(tmp) / f"warm{nsub}_{f}", nsub=nsub,
                   dt_factor=f, slit_tol=slit_tol)
    t = time.perf_counter()
    s = run_suspension((0.2, 0.5), 0.5, 0.12, n, strain, Path(tmp) / f"run{nsub}_{f}", nsub=nsub,
                       dt_factor=f, record=0.5, checkpoint_every=strain, slit_tol=slit_tol)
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


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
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
    p.add_argument("--out", type=Path, default=Path("results/benchmarks/suspension_speed.csv"))
    a = p.parse_args()
    if a.threads:
        numba.set_num_threads(a.threads)
    commit = source_commit()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        if a.variants and not a.run:
            p.error("--variants needs --from")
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


if __name__ == "__main__":
    main()
