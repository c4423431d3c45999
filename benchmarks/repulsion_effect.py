"""Effect of the short-range repulsion where it can be checked.

    NUMBA_NUM_THREADS=1 python benchmarks/repulsion_effect.py [--nsub 2] [--strength 1] [--gap 0.1]

Homogeneous stiff pair collisions (Ca 0.2) at δ = 0.125 and 0.25 and one stiff capsule held
at y0 = 1.25 above a wall, each with and without the repulsion (bie.repulsion.Repulsion);
sphere starts.  Writes results/benchmarks/repulsion_effect.csv: Δ or v_m both ways, the
relative change, the closest gap and the number of node pairs/walls in range.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from _common import write_csv
from bie.repulsion import Repulsion
from bie.scenes.collide import run_collide
from bie.scenes.migrate import run_migrate


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--nsub", type=int, default=2)
    p.add_argument("--strength", type=float, default=1.0)
    p.add_argument("--gap", type=float, default=0.1)
    a = p.parse_args()
    rows = []
    for delta in (0.125, 0.25):
        res = {}
        for name, rep in (("off", None), ("on", Repulsion(a.gap, a.strength))):
            s = run_collide(0.2, 0.2, delta, nsub=a.nsub, repulsion=rep)
            res[name] = s
            print(f"collide δ={delta} repulsion {name}: Δ={s['Delta'][0]:.6f} "
                  f"min gap {s['min_gap']:.4f} events {s['repulsion_events']}", flush=True)
        rows.append({"case": f"collide ss delta {delta}", "off": res["off"]["Delta"][0],
                     "on": res["on"]["Delta"][0],
                     "change": res["on"]["Delta"][0] / res["off"]["Delta"][0] - 1,
                     "min_gap_off": res["off"]["min_gap"], "min_gap_on": res["on"]["min_gap"],
                     "events": res["on"]["repulsion_events"]})
    res = {}
    for name, rep in (("off", None), ("on", Repulsion(a.gap, a.strength, walls=(0.0,)))):
        s = run_migrate(0.2, 1.25, nsub=a.nsub, repulsion=rep)
        res[name] = s
        print(f"migrate y0=1.25 repulsion {name}: v={s['vm']:.6f} min wall gap "
              f"{s['min_wall_gap']:.4f} events {s['repulsion_events']}", flush=True)
    rows.append({"case": "migrate y0 1.25 (one wall)", "off": res["off"]["vm"],
                 "on": res["on"]["vm"], "change": res["on"]["vm"] / res["off"]["vm"] - 1,
                 "min_gap_off": res["off"]["min_wall_gap"], "min_gap_on": res["on"]["min_wall_gap"],
                 "events": res["on"]["repulsion_events"]})
    for r in rows:
        r.update(nsub=a.nsub, strength=a.strength, gap=a.gap)
    write_csv(Path("results/benchmarks/repulsion_effect.csv"), rows)


if __name__ == "__main__":
    main()
