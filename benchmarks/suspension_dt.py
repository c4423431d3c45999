"""Time step against error in a developed suspension: dt factor, cost, trajectories.

    python benchmarks/suspension_dt.py RUN [--dt-factor 1.0 1.5 2.0] [--variants rk2:0.5 rkc4:0.5]
        [--strain 5] [--threads 1] [--out results/benchmarks/suspension_dt.csv]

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
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numba
from _common import resume_copy, scheme_factor, write_csv
from compare_series import load

from bie import schemes
from margio.files import source_commit


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", type=Path)
    p.add_argument("--dt-factor", type=float, nargs="+", default=[1.0, 1.5, 2.0])
    p.add_argument("--variants", nargs="+", type=scheme_factor, default=None,
                   help="SCHEME:FACTOR pairs (instead of --dt-factor, which is rk2's)")
    p.add_argument("--strain", type=float, default=5.0)
    p.add_argument("--threads", type=int, default=None)
    p.add_argument("--out", type=Path, default=Path("results/benchmarks/suspension_dt.csv"))
    a = p.parse_args()
    if a.threads:
        numba.set_num_threads(a.threads)
    rows, ref = [], None
    with tempfile.TemporaryDirectory() as tmp:
        for i, (scheme, f) in enumerate(a.variants or [("rk2", f) for f in a.dt_factor]):
            name = f"{i}_f{f}_{scheme}"         # a variant may be given twice (a repeat)
            s, meta, wall = resume_copy(a.run, Path(tmp) / name, a.strain, dt_factor=f,
                                        scheme=scheme)
            series = load(Path(tmp) / name)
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


if __name__ == "__main__":
    main()
