"""The machine's own speed: one fixed kernel, to read other timings against.

    python benchmarks/machine_speed.py

All-pairs Stokeslet point forces of 3888 random nodes (the node count of 24 nsub-2 capsules),
``bie._kernels.stokeslet_point_forces``, on 1 and 2 threads, the least of 10 calls after JIT.
On this 2-core machine it read 28–47 ms (1 thread) and 16–31 ms (2 threads) within one hour of
2026-12-18 with nothing else running: timings of different batches are not comparable, so
compare codes in one batch, alternated, and run this before and after.
"""
from __future__ import annotations

import time

import numba
import numpy as np

from bie import _kernels as K


def fixed_kernel_ms(threads: int, repeat: int = 10) -> float:
    """The least time (ms) of ``repeat`` calls of the fixed kernel on ``threads`` threads."""
    rng = np.random.default_rng(0)
    x = 3.0 * rng.normal(size=(3888, 3))
    f = rng.normal(size=x.shape)
    out = np.empty_like(x)
    me = np.arange(x.shape[0])
    K.stokeslet_point_forces(x, me, x, f, out)
    before = numba.get_num_threads()
    numba.set_num_threads(threads)
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        K.stokeslet_point_forces(x, me, x, f, out)
        best = min(best, time.perf_counter() - t)
    numba.set_num_threads(before)
    return 1e3 * best


def main():
    for threads in sorted({1, min(2, numba.config.NUMBA_NUM_THREADS)}):
        print(f"machine speed: all-pairs point forces of 3888 nodes, {threads} thread(s): "
              f"{fixed_kernel_ms(threads):.1f} ms (least of 10)")


if __name__ == "__main__":
    main()
