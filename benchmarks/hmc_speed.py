"""Speed of the HMC sampler and of the master-equation solver (prints figures).

    python benchmarks/hmc_speed.py [--tables DIR] [--threads 2] [--target 0.005]

Without --tables it writes and uses the synthetic tables of the tests
(v_m = A (1/y^2 - 1/(H-y)^2), smooth Delta).  Figures printed:

1. candidate pairs per second on one core (X_f = 0.5, N_p = 100, n0 = 0.026);
2. the X_f = 0.5 point at N_p = 100 with d-hat error <= target for both species on
   ``--threads`` threads (replicas = threads), and the same for X_f = 0.01, 0.99;
   the strain is grown until the error target is met with a reliable
   (>= 40 tau_int) batch-means window;
3. master-equation steady state at the default grid and the Richardson pair.
"""

from __future__ import annotations

import argparse
import os
import time

from _common import add_hmc_arguments, hmc_tables

from hmc import _kernels as K
from hmc import master, sampler
from hmc import tables as tb


def cand_rate(model, n0, strain=3e5):
    sampler.replica(model, n0, 100, 2e3, 0, obs_every=10.0)  # compile / load cache
    t, cpu = time.perf_counter(), time.process_time()
    raw = sampler.replica(model, n0, 100, strain, 1, obs_every=10.0)
    dt, dcpu = time.perf_counter() - t, time.process_time() - cpu
    c = raw["counts"]
    return c[K.C_CANDIDATES] / dt, c, dt, c[K.C_CANDIDATES] / dcpu


def point(model, n0, threads, target, strain=4e4, max_iter=6):
    """Grow the strain until d-hat err <= target for all species (reliable errors)."""
    for _ in range(max_iter):
        cpu = time.process_time()
        r = sampler.run(model, n0, 100, strain=strain, seed=1, replicas=threads, threads=threads, obs_every=5.0)
        r["cpu_time_s"] = time.process_time() - cpu
        worst = max(r["dhat_err"].values())
        if worst <= target and r["error_reliable"]:
            return r, strain
        grow = max((worst / target) ** 2 * 1.3, 1.5) if worst > target else 2.0
        strain *= grow
    return r, strain


def main():
    p = argparse.ArgumentParser()
    add_hmc_arguments(p)
    p.add_argument("--target", type=float, default=0.005)
    a = p.parse_args()
    folder, T = hmc_tables(a)
    print(f"tables: {folder}  n0={a.n0} xi={a.xi}")

    m = tb.suspension(T, 0.5, a.xi, "A")
    print(f"load average at start: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    rate, c, dt, rate_cpu = cand_rate(m, a.n0)
    print(f"[1] candidates/s (1 core, X_f=0.5, N_p=100): {rate / 1e6:.1f} M/s wall, {rate_cpu / 1e6:.1f} M/s CPU time "
          f"({c[K.C_CANDIDATES]} candidates in {dt:.2f} s; accepted {c[K.C_ACCEPTED] / c[K.C_CANDIDATES]:.3f}, "
          f"decided without moving {c[K.C_QUICK_REJECT] / c[K.C_CANDIDATES]:.3f})")

    for xf in (0.5, 0.01, 0.99):
        m = tb.suspension(T, xf, a.xi, "A")
        r, strain = point(m, a.n0, a.threads, a.target)
        errs = ", ".join(f"{s}: {r['dhat'][s]:.4f} +- {r['dhat_err'][s]:.4f}" for s in m.species)
        print(f"[2] X_f={xf}: N_p=100, {a.threads} replicas x strain {strain:.3g} on {a.threads} threads: "
              f"{r['wall_time_s']:.2f} s wall / {r['cpu_time_s']:.2f} s CPU (final run), d-hat {errs}, tau_int {max(r['tau_int_strain']):.0f}, "
              f"reliable={r['error_reliable']}, candidates {r['candidates']:.3g}")

    m = tb.suspension(T, 0.5, a.xi, "A")
    master.solve(m, a.n0, 32)  # compile / load cache
    for cells in (master.DEFAULT_CELLS // 2, master.DEFAULT_CELLS, 2 * master.DEFAULT_CELLS):
        t, cpu = time.perf_counter(), time.process_time()
        r = master.solve(m, a.n0, cells)
        print(f"[3] master X_f=0.5 cells={cells}: {time.perf_counter() - t:.2f} s wall / "
              f"{time.process_time() - cpu:.2f} s CPU, {r.steps} steps, "
              f"residual {r.residual:.1e}, d-hat s {r.dhat['s']:.5f} f {r.dhat['f']:.5f}")
    t = time.perf_counter()
    e = master.extrapolated(m, a.n0, master.DEFAULT_CELLS)
    print(f"[3] master Richardson ({e['cells']}): {time.perf_counter() - t:.2f} s, d-hat "
          + ", ".join(f"{s} {e['dhat'][s]:.5f} (grid err of fine {e['dhat_grid_err'][s]:.1e})" for s in m.species))


if __name__ == "__main__":
    main()
