"""One capsule in the periodic slit: the tabulated remainder (bie.slit.remainder_table) against the GGEM.

    python benchmarks/slit_table.py speed [--y0 1.25 2 5] [--degree 4 5 6] [--reps 40]
    NUMBA_NUM_THREADS=1 python benchmarks/slit_table.py migrate [--ca 0.2 0.5] [--y0 1.5 2 3 4]

``speed``: one nsub-2 capsule (Ca 0.2, its sphere stretched 1.15 × 0.9 × 1 so that it
carries membrane forces) in the migrate scene's box (2H, α from its node density), per
height: ms per velocity evaluation (median of ``--reps`` after a warm-up) in free space,
through the GGEM sum (tol 1e-4) and through the table (tol 1e-4, each degree), one batch;
the table's build time; each one's largest velocity error against the GGEM at tol 1e-8,
relative to the largest induced velocity.  Rows to results/benchmarks/slit_table_speed.csv.

``migrate``: ``python -m bie migrate --geometry slit`` (nsub 2, the defaults) per Ca and
height with the table, with the GGEM sum, and with the GGEM at ``--ref-tol`` (1e-6) as the
reference: v_m of each, their relative differences, wall times, steps, table builds.  Rows
to results/benchmarks/slit_table_migrate.csv.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numba
import numpy as np
from _common import write_csv

from bie.capsule import Capsule
from bie.flows import SimpleShear
from bie.greens import FREE_SPACE
from bie.mesh import icosphere_nodes
from bie.scenes.base import Scene
from bie.scenes.migrate import run_migrate
from bie.slit import PeriodicSlit
from bie.slit import TabulatedSlit
from margio.files import source_commit

H = 2 / 0.197
BOX = 2 * H
OUT = Path("results/benchmarks")


def _median_ms(fun, reps):
    fun()
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        fun()
        times.append(time.perf_counter() - t)
    return 1000 * float(np.median(times))


def speed(a):
    rows = []
    nodes = icosphere_nodes(2)
    density = nodes / (BOX * BOX * H)
    flow = SimpleShear()
    for y0 in a.y0:
        cap = Capsule.sphere(2, 0.2, (BOX / 2, y0, BOX / 2))
        c = cap.x.mean(axis=0)
        x = [c + (cap.x - c) * [1.15, 0.9, 1.0]]
        ref = Scene([cap], flow, PeriodicSlit(BOX, H, BOX, tol=1e-8, density=density))
        u_ref = ref.velocities(x)[0] - flow.velocity(x[0])
        scale = np.abs(u_ref).max()
        free_cap = Capsule.sphere(2, 0.2, (0.0, 0.0, 0.0))
        cf = free_cap.x.mean(axis=0)
        free = Scene([free_cap], flow, FREE_SPACE)
        xf = [cf + (free_cap.x - cf) * [1.15, 0.9, 1.0]]
        cases = [("free space", free, xf, None),
                 ("ggem", Scene([cap], flow, PeriodicSlit(BOX, H, BOX, tol=1e-4, density=density,
                                                           workers=numba.get_num_threads())), x, None)]
        for p in a.degree:
            g = TabulatedSlit(BOX, H, BOX, tol=1e-4, density=density,
                              workers=numba.get_num_threads(), degree=p)
            cases.append((f"table {p}", Scene([cap], flow, g), x, g))
        for name, scene, xs, g in cases:
            build = None
            if g is not None:
                t = time.perf_counter()
                scene.velocities(xs)
                build = time.perf_counter() - t
            ms = _median_ms(lambda: scene.velocities(xs), a.reps)
            err = (float(np.abs(scene.velocities(xs)[0] - flow.velocity(xs[0]) - u_ref).max()
                         / scale) if name != "free space" else None)
            rows.append({"y0": y0, "method": name, "ms_per_eval": ms, "first_call_s": build,
                         "rel_error": err, "threads": numba.get_num_threads(),
                         "commit": source_commit()})
            print(rows[-1], flush=True)
    write_csv(OUT / "slit_table_speed.csv", rows)


def migrate(a):
    rows = []
    for ca in a.ca:
        for y0 in a.y0:
            row = {"ca": ca, "y0": y0, "nsub": 2}
            for tag, kw in (("table", dict(slit_method="table")),
                            ("ggem", dict(slit_method="ggem")),
                            ("ref", dict(slit_method="ggem", slit_tol=a.ref_tol))):
                t = time.perf_counter()
                s = run_migrate(ca, y0, nsub=2, geometry="slit", **kw)
                row.update({f"vm_{tag}": s["vm"], f"wall_s_{tag}": time.perf_counter() - t,
                            f"steps_{tag}": s["steps"], f"converged_{tag}": s["converged"]})
                if tag == "table":
                    row["table_builds"] = s["slit_table_builds"]
            for tag in ("table", "ggem"):
                row[f"rel_diff_{tag}"] = (row[f"vm_{tag}"] - row["vm_ref"]) / abs(row["vm_ref"])
            row.update(ref_tol=a.ref_tol, threads=numba.get_num_threads(), commit=source_commit())
            rows.append(row)
            print(row, flush=True)
    write_csv(OUT / "slit_table_migrate.csv", rows)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="what", required=True)
    s = sub.add_parser("speed")
    s.add_argument("--y0", type=float, nargs="+", default=[1.25, 2.0, 5.0])
    s.add_argument("--degree", type=int, nargs="+", default=[5, 6, 8])
    s.add_argument("--reps", type=int, default=40)
    m = sub.add_parser("migrate")
    m.add_argument("--ca", type=float, nargs="+", default=[0.2, 0.5])
    m.add_argument("--y0", type=float, nargs="+", default=[1.5, 2.0, 3.0, 4.0])
    m.add_argument("--ref-tol", type=float, default=1e-6)
    a = p.parse_args()
    (speed if a.what == "speed" else migrate)(a)


if __name__ == "__main__":
    main()
