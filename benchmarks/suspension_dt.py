"""Time step against error in a developed suspension (issue 13): dt factor, cost, trajectories.

    python benchmarks/suspension_dt.py RUN [--dt-factor 1.0 1.5 2.0] [--strain 5] [--threads 1]
        [--out results/benchmarks/suspension_dt.csv]

A copy of the run folder RUN (e.g. ``data/suspension/phi12_xf0.5_n24_nsub2_s1``) is resumed
from its checkpoint for ``--strain`` at each dt factor (rk2).  Reported per factor: the time
step, steps, wall time, the largest volume error of any capsule at the end, and the largest
difference of the capsule centres (x, y) and of Taylor D from the run at the first factor at
their last common record.  The suspension is chaotic: the differences grow with strain for any
two factors, so compare them with each other and with the first factor's against half of it.
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numba
from _common import resume_copy, write_csv
from compare_series import load

from margio.files import source_commit


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", type=Path)
    p.add_argument("--dt-factor", type=float, nargs="+", default=[1.0, 1.5, 2.0])
    p.add_argument("--strain", type=float, default=5.0)
    p.add_argument("--threads", type=int, default=None)
    p.add_argument("--out", type=Path, default=Path("results/benchmarks/suspension_dt.csv"))
    a = p.parse_args()
    if a.threads:
        numba.set_num_threads(a.threads)
    rows, ref = [], None
    with tempfile.TemporaryDirectory() as tmp:
        for f in a.dt_factor:
            s, meta, wall = resume_copy(a.run, Path(tmp) / f"f{f}", a.strain, dt_factor=f)
            series = load(Path(tmp) / f"f{f}")
            last = series[-1]
            row = {"run": str(a.run), "from_strain": meta["t"], "strain": a.strain,
                   "dt_factor": f, "dt_last": s["dt"], "steps": s["steps"] - meta["steps"],
                   "wall_s": wall, "max_volume_error": max(abs(v) for v in s["volume_error"])}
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


if __name__ == "__main__":
    main()
