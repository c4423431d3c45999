"""Speed of one single-layer velocity evaluation (production quadrature).

    python benchmarks/bie_speed.py [--nsub 3] [--repeat 50]

Prints the best and median wall time after JIT and the rate of regular-rule
kernel evaluations (targets × elements × rule points per second).
"""
import argparse
import time

import numba
import numpy as np

from bie import greens, mesh
from bie.membrane import NeoHookean
from bie.quadrature import QuadratureOptions, SingleLayer


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--nsub", type=int, default=3)
    p.add_argument("--repeat", type=int, default=50)
    p.add_argument("--order", type=int, default=QuadratureOptions().order)
    a = p.parse_args()
    m = mesh.icosphere(a.nsub)
    x = m.x * [1.3, 0.85, 0.9]                    # a deformed capsule
    mem = NeoHookean(m, 5.0)
    f = mem.traction(x)
    for name, g in (("free", greens.free_space()), ("blake h=2", greens.blake(-2.0))):
        sl = SingleLayer(g, QuadratureOptions(order=a.order))
        sl.velocity(x, m.faces, f)                # JIT / cache load
        ts = []
        for _ in range(a.repeat):
            t = time.perf_counter()
            sl.velocity(x, m.faces, f)
            ts.append(time.perf_counter() - t)
        nq = len(sl._w)
        evals = m.n_nodes * m.n_faces * nq * (2 if g.kind else 1)
        print(f"{name:10s} nsub={a.nsub} nodes={m.n_nodes} order={a.order} "
              f"threads={numba.get_num_threads()}: best {min(ts) * 1e3:.2f} ms, "
              f"median {np.median(ts) * 1e3:.2f} ms, "
              f"{evals / min(ts) / 1e6:.0f} M kernel evaluations/s")
    t = time.perf_counter()
    for _ in range(a.repeat):
        mem.forces(x)
    print(f"membrane forces nsub={a.nsub}: {(time.perf_counter() - t) / a.repeat * 1e3:.3f} ms")


if __name__ == "__main__":
    main()
