"""The volume error of a suspension leaving its rest spheres: the start ramp.

    python benchmarks/start_volume.py [--variants rk2:1.0 rkc4:0.75] [--seed 3] [--xf 0]
        [--phi 0.12] [--strain 5] [--ramp 1.0] [--out results/benchmarks/start_volume.csv]

Capsules leave their rest shapes fastest in their first strain, where one long step of a
stretched scheme (rkc*, :data:`bie.schemes.STEP_SCALE`) leaves a volume error the later steps
pull back.  Each SCHEME:FACTOR variant steps the N 24, nsub 2 suspension scene of ``--seed``
from rest with :class:`bie.solver.AutoDt` (``--ramp`` strain of ramp, 0: none) for ``--strain``
and reports the largest |V/V0 − 1| of any capsule after the first step and over the run
(``Solver.volume_error_max``), the first and the last step, and the steps taken.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from _common import scheme_factor, write_csv

from bie.scenes.suspension import suspension_scene
from bie.solver import START_RAMP, AutoDt, Solver
from margio.files import source_commit


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--variants", nargs="+", type=scheme_factor,
                   default=[("rk2", 1.0), ("rkc4", 0.75)])
    p.add_argument("--seed", type=int, default=3)
    p.add_argument("--xf", type=float, default=0.0)
    p.add_argument("--phi", type=float, default=0.12)
    p.add_argument("--strain", type=float, default=5.0)
    p.add_argument("--ramp", type=float, nargs="+", default=[START_RAMP])
    p.add_argument("--out", type=Path, default=Path("results/benchmarks/start_volume.csv"))
    a = p.parse_args()
    rows, commit = [], source_commit()
    for scheme, f in a.variants:
        for ramp in a.ramp:
            scene, _, _ = suspension_scene((0.2, 0.5), a.xf, a.phi, 24, 0.197, 2, a.seed,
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


if __name__ == "__main__":
    main()
