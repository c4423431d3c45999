"""Time step against the error of a pair collision: Δ by scheme and dt factor.

    python benchmarks/collide_dt.py [--pairs 0.2:0.2:0.25 0.2:0.5:0.125]
        [--variants rk2:0.25 rk2:1.0 rk2:1.5 rkc4:0.75] [--nsub 2]
        [--out results/benchmarks/collide_dt.csv]

A suspension's trajectories are chaotic, so the difference of two time steps there grows
with strain whatever its size (``suspension_dt.py``).  A pair collision in free space is
not: its cross-stream displacements Δ (the HMC model's input, :mod:`hmc.tables`) converge
with the step.  For each pair CA1:CA2:δ (spheres at the start, as the table rule) each
SCHEME:FACTOR variant runs :func:`bie.scenes.collide.run_collide` with output only every
1 strain (so the output cadence does not cap the step); reported: steps, evaluations of
the velocity (steps × stages), wall time, Δ₁ and Δ₂ and their relative errors against the
first variant (the reference: make it the shortest step).
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

from _common import scheme_factor, write_csv

from bie import schemes
from bie.scenes.collide import run_collide
from margio.files import source_commit


def pair(text):
    """CA1:CA2:δ."""
    try:
        ca1, ca2, d = (float(v) for v in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"pair {text!r}: expected CA1:CA2:OFFSET") from None
    return ca1, ca2, d


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--pairs", nargs="+", type=pair, default=[(0.2, 0.2, 0.25), (0.2, 0.5, 0.125)])
    p.add_argument("--variants", nargs="+", type=scheme_factor,
                   default=[("rk2", 0.25), ("rk2", 1.0), ("rk2", 1.5), ("rk2", 2.0),
                            ("rkc3", 0.75), ("rkc4", 0.75), ("rkc4", 1.0)])
    p.add_argument("--nsub", type=int, default=2)
    p.add_argument("--out", type=Path, default=Path("results/benchmarks/collide_dt.csv"))
    a = p.parse_args()
    commit, rows = source_commit(), []
    for ca1, ca2, d in a.pairs:
        ref = None
        for scheme, f in a.variants:
            t = time.perf_counter()
            s = run_collide(ca1, ca2, d, nsub=a.nsub, dt_factor=f, scheme=scheme, every=1.0)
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


if __name__ == "__main__":
    main()
