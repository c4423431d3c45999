"""Speed of the HMC sampler and of the master-equation solver (prints figures).

    python benchmarks/hmc_speed.py [--tables DIR] [--threads 2] [--target 0.005]
    python benchmarks/hmc_speed.py --chunks [--repeat 5]

Without --tables it writes and uses the synthetic tables of the tests
(v_m = A (1/y^2 - 1/(H-y)^2), smooth Delta).  Figures printed:

1. candidate pairs per second on one core (X_f = 0.5, N_p = 100, n0 = 0.026);
2. the X_f = 0.5 point at N_p = 100 with d-hat error <= target for both species on
   ``--threads`` threads (replicas = threads), and the same for X_f = 0.01, 0.99;
   the strain is grown until the error target is met with a reliable
   (>= 40 tau_int) batch-means window;
3. master-equation steady state at the default grid and the Richardson pair.

``--chunks`` prints only the cost of running the kernel in chunks (what lets Ctrl-C stop a
run, ``hmc.sampler.CHUNK_SECONDS``): one replica through ``sampler.replica`` against one
``K.simulate`` call of the same run (bit-equal), alternated ``--repeat`` times, on one core;
and the cost of one return to Python, from the same run cut into 4000 kernel calls against one
(a difference far above the timing noise of a whole run).
"""

from __future__ import annotations

import argparse
import os
import time

from _common import add_hmc_arguments, hmc_tables

from hmc import _kernels as K
from hmc import master, sampler
from hmc.model import suspension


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


def chunk_cost(model, n0, repeat, strain=2e6, obs_every=10.0):
    """Wall time of a chunked replica and of the one-call kernel for the same run, alternated."""
    import numpy as np

    sampler.replica(model, n0, 100, 2e3, 0, obs_every=obs_every)  # compile / load cache
    chunked, whole = [], []
    for _ in range(repeat):
        t = time.perf_counter()
        raw = sampler.replica(model, n0, 100, strain, 1, obs_every=obs_every)
        chunked.append(time.perf_counter() - t)
        # the same replica in one kernel call: the start replica() draws, then K.simulate
        ss = np.random.SeedSequence(1)
        k_seed = np.uint64(ss.generate_state(1, dtype=np.uint64)[0])
        rng = np.random.default_rng(ss)
        nums = sampler.species_numbers(model.xf, 100, model.species)
        sp = np.concatenate([np.full(nums[a], q, dtype=np.int64) for q, a in enumerate(model.species)])
        rng.shuffle(sp)
        y = rng.uniform(1.0, model.H - 1.0, 100)
        n_obs = int(round(strain / obs_every))
        t = time.perf_counter()
        dsum, *_ = K.simulate(y, sp, *sampler.pack_model(model), model.H, model.delta_cut, 100 / (n0 * model.H),
                              n_obs, obs_every, sampler.DEFAULT_BINS, max(1, n_obs // 400), k_seed, True, True, 0)
        whole.append(time.perf_counter() - t)
        assert np.array_equal(raw["y"], y), "the chunked run differs from the one-call run"
    return np.median(chunked), np.median(whole), n_obs


def per_chunk_cost(model, n0, chunks=4000, strain=4e5, obs_every=10.0, repeat=3):
    """Seconds one return to Python costs: the same run in ``chunks`` kernel calls against one
    (bit-equal), medians of ``repeat``; a run cut every ``CHUNK_SECONDS`` pays this share."""
    import numpy as np

    n_obs = int(round(strain / obs_every))

    def timed(n_chunks):
        rng = np.random.default_rng(3)
        y = rng.uniform(1.0, model.H - 1.0, 100)
        sp = rng.permutation(np.arange(100) % 2).astype(np.int64)
        sim = K.Simulation(y, sp, *sampler.pack_model(model), model.H, model.delta_cut, 100 / (n0 * model.H), n_obs,
                           obs_every, sampler.DEFAULT_BINS, max(1, n_obs // 400), np.uint64(7), True, True, 0)
        stops = np.linspace(0, n_obs, n_chunks + 1).round().astype(int)[1:]
        t = time.perf_counter()
        for stop in stops:
            sim.advance(int(stop))
        return time.perf_counter() - t, sim.y.copy()

    timed(2)  # compile / load cache
    many, one = [], []
    for _ in range(repeat):
        dt, y_many = timed(chunks)
        many.append(dt)
        dt, y_one = timed(1)
        one.append(dt)
        assert np.array_equal(y_many, y_one), "the chunked run differs from the one-call run"
    m, o = np.median(many), np.median(one)
    return (m - o) / (chunks - 1), m, o


def main():
    p = argparse.ArgumentParser()
    add_hmc_arguments(p)
    p.add_argument("--target", type=float, default=0.005)
    p.add_argument("--chunks", action="store_true", help="only the cost of the chunked kernel")
    p.add_argument("--repeat", type=int, default=5)
    a = p.parse_args()
    folder, T = hmc_tables(a)
    print(f"tables: {folder}  n0={a.n0} xi={a.xi}")
    if a.chunks:
        print(f"load average at start: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
        ch, wh, n_obs = chunk_cost(suspension(T, 0.5, a.xi, "A"), a.n0, a.repeat)
        print(f"[chunks] X_f=0.5, N_p=100, 2e6 strain ({n_obs} observations): chunked replica {ch:.3f} s, "
              f"one kernel call {wh:.3f} s (medians of {a.repeat}); cost of the chunks {100 * (ch / wh - 1):+.2f} %")
        per, many, one = per_chunk_cost(suspension(T, 0.5, a.xi, "A"), a.n0)
        print(f"[chunk return] 4000 kernel calls {many:.3f} s against one {one:.3f} s: {per * 1e6:.1f} us a return; "
              f"at one return every CHUNK_SECONDS = {sampler.CHUNK_SECONDS:g} s: "
              f"{100 * per / sampler.CHUNK_SECONDS:.3f} %")
        return

    m = suspension(T, 0.5, a.xi, "A")
    print(f"load average at start: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    rate, c, dt, rate_cpu = cand_rate(m, a.n0)
    print(f"[1] candidates/s (1 core, X_f=0.5, N_p=100): {rate / 1e6:.1f} M/s wall, {rate_cpu / 1e6:.1f} M/s CPU time "
          f"({c[K.C_CANDIDATES]} candidates in {dt:.2f} s; accepted {c[K.C_ACCEPTED] / c[K.C_CANDIDATES]:.3f}, "
          f"decided without moving {c[K.C_QUICK_REJECT] / c[K.C_CANDIDATES]:.3f})")

    for xf in (0.5, 0.01, 0.99):
        m = suspension(T, xf, a.xi, "A")
        r, strain = point(m, a.n0, a.threads, a.target)
        errs = ", ".join(f"{s}: {r['dhat'][s]:.4f} +- {r['dhat_err'][s]:.4f}" for s in m.species)
        print(f"[2] X_f={xf}: N_p=100, {a.threads} replicas x strain {strain:.3g} on {a.threads} threads: "
              f"{r['wall_time_s']:.2f} s wall / {r['cpu_time_s']:.2f} s CPU (final run), d-hat {errs}, tau_int {max(r['tau_int_strain']):.0f}, "
              f"reliable={r['error_reliable']}, candidates {r['candidates']:.3g}")

    m = suspension(T, 0.5, a.xi, "A")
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
