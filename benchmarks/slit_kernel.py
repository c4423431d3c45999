"""Periodic-slit Green's function (GGEM): accuracy against cost, and the cost of a scene.

    python benchmarks/slit_kernel.py accuracy        # → results/benchmarks/slit_accuracy.csv
    python benchmarks/slit_kernel.py speed           # → results/benchmarks/slit_speed.csv
    python benchmarks/slit_kernel.py floor           # → results/benchmarks/slit_floor.csv

``accuracy``: the nodes of 24 rest spheres (nsub 2, 3888 nodes) at φ_v = 0.12 in the box
Lx = Lz = 9.08, H = 10.152 (2a/H = 0.197), random unit-variance nodal forces; velocities at
the nodes (each node's own term its regular part) for several tolerances and α, against the
settings of tol 1e-9; max error over max velocity, time per evaluation (after JIT), grid and
cutoff; then the default's Chebyshev degree in y scaled by 1.25, 0.9 and 0.8 (``ny_factor``).  ``speed``: one velocity evaluation of the scene (membrane forces, GGEM sum, near
corrections) for N = 24, 48, 96 capsules at fixed φ_v, and one capsule in the slit against
the same capsule in free space (α from the density of its nodes, as the migrate scene
chooses it, and the default the suspension keeps); the share of the GGEM parts (local, spreading, grid solve,
gather) and of the near corrections.  ``floor``: what bounds the N = 24 evaluation from below
on this machine: the grid points each source is spread to (for α at 0.8, 1 and 1.25 of its
default: the count is set by the tolerance, not by α), the spreading's time per point update
(one and two threads), every part of one scene evaluation on one and two threads, and the
machine's fixed kernel (``benchmarks/machine_speed.py``) in the same batch.
"""
from __future__ import annotations

import argparse
import csv
import dataclasses
import platform
import time
from pathlib import Path

import numba
import numpy as np

from bie.capsule import Capsule
from bie.flows import SimpleShear
from bie.scenes.base import Scene
from bie.slit import PeriodicSlit, SlitSettings
from margio.files import source_commit

OUT = Path("results/benchmarks")
H = 2 / 0.197


def box_for(n, phi=0.12):
    return float(np.sqrt(n * 4 * np.pi / 3 / (phi * H)))


def centres(n, L, seed=1, gap=0.1):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        c = rng.uniform([0, 1 + gap, 0], [L, H - 1 - gap, L])
        d = np.array(out) - c if out else np.zeros((0, 3))
        if len(d):
            d[:, 0] -= L * np.round(d[:, 0] / L)
            d[:, 2] -= L * np.round(d[:, 2] / L)
        if not len(d) or np.linalg.norm(d, axis=1).min() > 2 + gap:
            out.append(c)
    return np.array(out)


def timed(fun, repeat=3):
    fun()
    t = time.perf_counter()
    for _ in range(repeat):
        out = fun()
    return out, (time.perf_counter() - t) / repeat


def accuracy():
    n = 24
    L = box_for(n)
    caps = [Capsule.sphere(2, 0.2, tuple(c)) for c in centres(n, L)]
    x = np.concatenate([c.x for c in caps])
    f = np.random.default_rng(2).normal(size=x.shape)
    me = np.arange(x.shape[0])
    ref = PeriodicSlit(L, H, L, tol=1e-9).point_forces(x, x, f, target_sources=me)
    scale = np.abs(ref).max()
    rows = []
    for tol in (1e-3, 5e-4, 2e-4, 1e-4, 1e-5, 1e-6, 1e-7):
        base = SlitSettings.for_tolerance(L, H, L, tol)
        for alpha in sorted({base.alpha, 0.8 * base.alpha, 1.25 * base.alpha}):
            s = SlitSettings.for_tolerance(L, H, L, tol, alpha=alpha)
            try:
                g = PeriodicSlit(L, H, L, settings=s)
            except ValueError as e:
                print(f"tol {tol:g} alpha {alpha:.3g}: {e}")
                continue
            u, dt = timed(lambda g=g: g.point_forces(x, x, f, target_sources=me))
            row = {"tol": tol, "alpha": round(alpha, 4), "default": alpha == base.alpha,
                   "grid": f"{s.nx}x{s.ny + 1}x{s.nz}", "cutoff": round(s.cutoff, 3),
                   "image_cutoff": round(s.image_cutoff, 3), "order": s.order,
                   "rel_error": float(np.abs(u - ref).max() / scale),
                   "rms_error": float(np.sqrt(((u - ref) ** 2).mean()) / np.sqrt((ref**2).mean())),
                   "ms_per_eval": 1e3 * dt}
            rows.append(row)
            print(row, flush=True)
    # the Chebyshev degree in y: the default (k_max H/2) scaled, at the default α
    for tol in (1e-4, 1e-6):
        base = SlitSettings.for_tolerance(L, H, L, tol)
        for factor in (1.25, 0.9, 0.8):
            s = dataclasses.replace(base, ny=max(16, 2 * round(factor * base.ny / 2)))
            g = PeriodicSlit(L, H, L, settings=s)
            u, dt = timed(lambda g=g: g.point_forces(x, x, f, target_sources=me))
            row = {"tol": tol, "alpha": round(base.alpha, 4), "default": False,
                   "grid": f"{s.nx}x{s.ny + 1}x{s.nz}", "cutoff": round(s.cutoff, 3),
                   "image_cutoff": round(s.image_cutoff, 3), "order": s.order,
                   "ny_factor": factor,
                   "rel_error": float(np.abs(u - ref).max() / scale),
                   "rms_error": float(np.sqrt(((u - ref) ** 2).mean()) / np.sqrt((ref**2).mean())),
                   "ms_per_eval": 1e3 * dt}
            rows.append(row)
            print(row, flush=True)
    return rows


def _parts(g, x, f):
    """Time of each GGEM part for nodal forces f at the nodes x."""
    me = np.arange(x.shape[0])
    cells = g._cell_list(x)
    _, t_local = timed(lambda: g.local(x, x, f, me, cells))
    _, t_spread = timed(lambda: g._spread(x, f))
    grid = g._spread(x, f)
    walls = [np.zeros((3, g.settings.nx, g.settings.nz))] * 2
    # the solve returns the velocity on the gather grid (refined in x and z)
    _, t_solve = timed(lambda: g.stokes.solve(grid, *walls, refine=g._fine_shape))
    _, t_walls = timed(lambda: [g.local(p, x, f, cells=cells) for p in g._wall_pts])
    fld = g.stokes.solve(grid, refine=g._fine_shape)
    _, t_gather = timed(lambda: g.gather(fld, x))
    return {"local_ms": 1e3 * t_local, "spread_ms": 1e3 * t_spread, "solve_ms": 1e3 * t_solve,
            "wall_data_ms": 1e3 * t_walls, "gather_ms": 1e3 * t_gather}


def speed():
    rows = []
    for n in (24, 48, 96):
        L = box_for(n)
        caps = [Capsule.sphere(2, 0.2, tuple(c)) for c in centres(n, L)]
        xs = [c.x + 0.02 * np.random.default_rng(i).normal(size=c.x.shape)
              for i, c in enumerate(caps)]
        g = PeriodicSlit(L, H, L, tol=1e-4)         # α as the suspension scene chooses it
        sc = Scene(caps, SimpleShear(), g)
        _, dt = timed(lambda: sc.velocities(xs), repeat=2)
        x = np.concatenate(xs)
        f = np.random.default_rng(3).normal(size=x.shape)
        row = {"case": f"N={n} nsub 2 phi 0.12", "nodes": x.shape[0], "box": round(L, 3),
               "slit": repr(g), "ms_per_eval": 1e3 * dt, **_parts(g, x, f)}
        rows.append(row)
        print(row, flush=True)
    # one capsule: slit (box 2H) against free space
    from bie.greens import free_space
    L = 2 * H
    cap = Capsule.sphere(2, 0.2, (L / 2, H / 2, L / 2))
    x = [cap.x + 0.02 * np.random.default_rng(0).normal(size=cap.x.shape)]
    for name, green in (("one capsule, slit box 2H, alpha from its density (migrate's)",
                         PeriodicSlit(L, H, L, tol=1e-4, density=cap.x.shape[0] / (L * L * H))),
                        ("one capsule, slit box 2H, the dense default alpha",
                         PeriodicSlit(L, H, L, tol=1e-4)),
                        ("one capsule, free space", free_space())):
        sc = Scene([cap], SimpleShear(), green)
        _, dt = timed(lambda sc=sc: sc.velocities(x), repeat=5)
        rows.append({"case": name, "nodes": cap.x.shape[0], "slit": repr(green),
                     "ms_per_eval": 1e3 * dt})
        print(rows[-1], flush=True)
    return rows


def spread_points(g, x) -> int:
    """Grid points within the spreading ball of each source, summed (what the kernel visits)."""
    s = g.settings
    gx = np.arange(s.nx) * g.lx / s.nx
    gz = np.arange(s.nz) * g.lz / s.nz
    total = 0
    for xs in x:
        dx = gx - xs[0]
        dx -= g.lx * np.round(dx / g.lx)
        dz = gz - xs[2]
        dz -= g.lz * np.round(dz / g.lz)
        dy = g.ygrid - xs[1]
        r2 = dx[:, None, None] ** 2 + dy[None, :, None] ** 2 + dz[None, None, :] ** 2
        total += int(np.count_nonzero(r2 <= s.support ** 2))
    return total


def floor():
    from machine_speed import fixed_kernel_ms

    n = 24
    L = box_for(n)
    caps = [Capsule.sphere(2, 0.2, tuple(c)) for c in centres(n, L)]
    xs = [c.x + 0.02 * np.random.default_rng(i).normal(size=c.x.shape) for i, c in enumerate(caps)]
    x = np.concatenate(xs)
    f = np.random.default_rng(3).normal(size=x.shape)
    rows = []
    base = SlitSettings.for_tolerance(L, H, L, 1e-4)
    for factor in (0.8, 1.0, 1.25):
        s = SlitSettings.for_tolerance(L, H, L, 1e-4, alpha=factor * base.alpha)
        g = PeriodicSlit(L, H, L, settings=s)
        pts = spread_points(g, x)
        rows.append({"case": f"spreading points, alpha x{factor:g}", "nodes": x.shape[0],
                     "slit": repr(g), "points_per_source": pts / x.shape[0],
                     "grid_points": s.nx * (s.ny + 1) * s.nz})
        print(rows[-1], flush=True)
    g = PeriodicSlit(L, H, L, tol=1e-4)
    sc = Scene(caps, SimpleShear(), g)
    pts = spread_points(g, x)
    top = numba.get_num_threads()
    for threads in sorted({1, min(2, top)}):
        numba.set_num_threads(threads)
        _, t_spread = timed(lambda: g._spread(x, f), repeat=5)
        sc.velocities(xs)
        times = []
        parts = []
        for _ in range(5):
            g.timings.update(dict.fromkeys(g.timings, 0.0))
            t = time.perf_counter()
            sc.velocities(xs)
            times.append(time.perf_counter() - t)
            parts.append(dict(g.timings))
        k = int(np.argsort(times)[len(times) // 2])
        part = {f"{p}_ms": 1e3 * v for p, v in parts[k].items()}
        corrections = sum(part[f"{p}_ms"] for p in ("self", "wall_images", "near"))
        rows.append({"case": f"N=24 nsub 2 phi 0.12, {threads} thread(s)", "nodes": x.shape[0],
                     "slit": repr(g), "threads": threads, "ms_per_eval": 1e3 * times[k],
                     **part, "corrections_ms": corrections,
                     "spread_alone_ms": 1e3 * t_spread,
                     "ns_per_point_update": 1e9 * t_spread / pts,
                     "machine_kernel_ms": fixed_kernel_ms(threads)})
        print(rows[-1], flush=True)
    numba.set_num_threads(top)
    return rows


def main():
    p = argparse.ArgumentParser()
    p.add_argument("what", choices=("accuracy", "speed", "floor"))
    a = p.parse_args()
    rows = {"accuracy": accuracy, "speed": speed, "floor": floor}[a.what]()
    commit = source_commit()
    for r in rows:
        r.setdefault("threads", numba.get_num_threads())
        r.update(commit=commit, machine=platform.node())
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / f"slit_{a.what}.csv"
    keys = list(dict.fromkeys(k for r in rows for k in r))
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
