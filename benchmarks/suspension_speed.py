"""Speed of the suspension run (issue 13): strain units per hour, where the time goes, memory.

    python benchmarks/suspension_speed.py [--n 24] [--nsub 1 2] [--dt-factor 0.5 1.0]
        [--strain 1.0] [--threads 2] [--out results/benchmarks/suspension_speed.csv]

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
"""
from __future__ import annotations

import argparse
import resource
import tempfile
import time
from pathlib import Path

import numba
from _common import write_csv

from bie.scenes.suspension import run_suspension
from margio.files import source_commit


def one(n, nsub, f, strain, tmp):
    run_suspension((0.2, 0.5), 0.5, 0.12, n, 0.02, Path(tmp) / f"warm{nsub}_{f}", nsub=nsub,
                   dt_factor=f)
    t = time.perf_counter()
    s = run_suspension((0.2, 0.5), 0.5, 0.12, n, strain, Path(tmp) / f"run{nsub}_{f}", nsub=nsub,
                       dt_factor=f, record=0.5, checkpoint_every=strain)
    wall = time.perf_counter() - t
    parts = s["session_time_parts_s"]
    total = sum(parts.values())
    row = {"n": n, "nsub": nsub, "dt_factor": f, "strain": s["strain"], "steps": s["steps"],
           "dt": s["dt"], "wall_s": wall, "strain_per_hour": s["strain"] / wall * 3600,
           "ms_per_eval": 1000 * wall / (2 * s["steps"]),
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
    p.add_argument("--out", type=Path, default=Path("results/benchmarks/suspension_speed.csv"))
    a = p.parse_args()
    if a.threads:
        numba.set_num_threads(a.threads)
    commit = source_commit()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for nsub in a.nsub:
            for f in a.dt_factor:
                r = one(a.n, nsub, f, a.strain, tmp)
                r["commit"] = commit
                rows.append(r)
                print({k: (round(v, 4) if isinstance(v, float) else v) for k, v in r.items()},
                      flush=True)
    write_csv(a.out, rows)


if __name__ == "__main__":
    main()
