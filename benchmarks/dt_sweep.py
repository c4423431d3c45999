"""Largest stable time step of the explicit membrane dynamics (shear scene).

    python benchmarks/dt_sweep.py [--nsub 2 3] [--ca 0.05 0.2 0.5 1.0] [--strain 3]
        [--scheme rk2 rkc4]

For each (scheme, nsub, Ca) the safety factor f of dt = f·min(scale·Ca, 1)·h_min
(scale: the scheme's :data:`bie.schemes.STEP_SCALE`) is bisected: a run is *stable*
when it reaches the strain without a blow-up error and its final Taylor D agrees
with the reference run of the same scheme (f = DT_FACTOR/4) within 2 %.  Prints
and writes ``results/benchmarks/dt_sweep.csv`` with the largest stable f, the
default DT_FACTOR, the margin f_max / DT_FACTOR, the largest stable step of the
rest sphere ``dt_max`` and ``dt_max_per_evaluation`` (over the scheme's stages, the
number that decides the cost): if the real-axis stability interval is what limits
the step, f_max is the same for every scheme.
"""
import argparse
from pathlib import Path

from _common import write_csv

from bie import schemes
from bie.capsule import Capsule
from bie.errors import BlowUp
from bie.scenes.shear import run_shear
from bie.solver import DT_FACTOR


def stable(ca, nsub, f, strain, d_ref, scheme="rk2"):
    try:
        # one output at the end: the output interval must not cap dt
        s = run_shear(ca, nsub, strain, dt_factor=f, every=strain, scheme=scheme)
    except BlowUp:
        return False
    return abs(s["D"] / d_ref - 1) < 0.02


def largest_stable(ca, nsub, strain, lo=DT_FACTOR, hi=16 * DT_FACTOR, iters=6, scheme="rk2"):
    d_ref = run_shear(ca, nsub, strain, dt_factor=DT_FACTOR / 4, every=strain,
                      scheme=scheme)["D"]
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


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--nsub", type=int, nargs="+", default=[2, 3])
    p.add_argument("--ca", type=float, nargs="+", default=[0.05, 0.2, 0.5, 1.0])
    p.add_argument("--strain", type=float, default=3.0)
    p.add_argument("--scheme", nargs="+", default=["rk2"], choices=sorted(schemes.SCHEMES))
    p.add_argument("--out", type=Path, default=Path("results/benchmarks/dt_sweep.csv"))
    a = p.parse_args()
    rows = []
    for scheme in a.scheme:
        for nsub in a.nsub:
            for ca in a.ca:
                fmax = largest_stable(ca, nsub, a.strain, scheme=scheme)
                margin = None if fmax is None else fmax / DT_FACTOR
                t = Capsule.sphere(nsub, ca).stable_time(scale=schemes.STEP_SCALE[scheme])
                dt_max = None if fmax is None else fmax * t
                rows.append({"scheme": scheme, "nsub": nsub, "ca": ca, "f_max_stable": fmax,
                             "dt_factor": DT_FACTOR, "margin": margin, "dt_max": dt_max,
                             "dt_max_per_evaluation": None if dt_max is None
                             else dt_max / schemes.STAGES[scheme]})
                print(rows[-1], flush=True)
    write_csv(a.out, rows)


if __name__ == "__main__":
    main()
