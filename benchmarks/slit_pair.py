"""A capsule pair in a large periodic slit against free space (near-pair corrections).

    python benchmarks/slit_pair.py velocities     # static pair, pair-induced lateral velocity
    python benchmarks/slit_pair.py collision      # Δ of a Ca 0.5 pair collision, δ = 1, nsub 1

``velocities``: two deformed Ca 0.5 capsules at mid-height of a 45³ slit box (α 0.5,
tol 1e-4), centres (∓dx/2, H/2 ± 0.5, 0) for dx = 2.3, 3, 4.5, 7 at nsub 1 and 2; the pair-
induced lateral velocity of capsule 1 (its centroid v_y in the pair minus alone) in the slit
and in free space, and the largest nodal velocity difference.  Far from the walls and images
the two must agree (the walls are 22a away).  ``collision``: the symmetric free-space
collision against the same pair in 30³ and 45³ slit boxes (tol 1e-3), x0 = x_end = 3.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from bie.capsule import Capsule
from bie.flows import SimpleShear
from bie.scenes.base import Scene
from bie.scenes.collide import run_collide
from bie.slit import PeriodicSlit, SlitSettings


def velocities():
    L = 45.0
    g = PeriodicSlit(L, L, L, settings=SlitSettings.for_tolerance(L, L, L, 1e-4, alpha=0.5))
    flow = SimpleShear(y0=L / 2)
    print("nsub  dx   v_y pair-induced: free      slit     rel. diff   max node |du|")
    for nsub in (1, 2):
        for dx in (2.3, 3.0, 4.5, 7.0):
            caps = [Capsule.sphere(nsub, 0.5, (-dx / 2, L / 2 + 0.5, 0.0)),
                    Capsule.sphere(nsub, 0.5, (dx / 2, L / 2 - 0.5, 0.0))]
            xs = [c.x + 0.1 * np.sin(2 * c.x) for c in caps]
            uf = Scene(caps, flow).velocities(xs)
            us = Scene(caps, flow, g).velocities(xs)
            alone_f = Scene(caps[:1], flow).velocities(xs[:1])[0].mean(axis=0)[1]
            alone_s = Scene(caps[:1], flow, g).velocities(xs[:1])[0].mean(axis=0)[1]
            vf = uf[0].mean(axis=0)[1] - alone_f
            vs = us[0].mean(axis=0)[1] - alone_s
            du = max(np.abs(a - b).max() for a, b in zip(uf, us))
            print(f"{nsub:4d}  {dx:3.1f}  {vf:+.5f}  {vs:+.5f}  {(vs - vf) / abs(vf):+8.2%}   {du:.2e}",
                  flush=True)


def collision():
    free = run_collide(0.5, 0.5, 1.0, nsub=1, x0=3.0, x_end=3.0)["Delta"][0]
    print(f"free space: Δ = {free:.5f}")
    for L, alpha in ((30.0, 0.6), (45.0, 0.5)):
        g = PeriodicSlit(L, L, L, settings=SlitSettings.for_tolerance(L, L, L, 1e-3, alpha=alpha))
        t = time.perf_counter()
        d = run_collide(0.5, 0.5, 1.0, nsub=1, x0=3.0, x_end=3.0, green=g, y_center=L / 2,
                        symmetric=False)["Delta"]
        print(f"slit {L:g}³: Δ = {d[0]:.5f}, {d[1]:.5f} ({(d[0] - free) / free:+.2%}), "
              f"{time.perf_counter() - t:.0f} s", flush=True)


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("what", choices=("velocities", "collision"))
    {"velocities": velocities, "collision": collision}[p.parse_args().what]()
