"""Periodic-slit Green's function (GGEM): accuracy against cost, and the cost of a scene.

    python benchmarks/slit_kernel.py accuracy        # → results/benchmarks/slit_accuracy.csv
    python benchmarks/slit_kernel.py speed           # → results/benchmarks/slit_speed.csv

``accuracy``: the nodes of 24 rest spheres (nsub 2, 3888 nodes) at φ_v = 0.12 in the box
Lx = Lz = 9.08, H = 10.152 (2a/H = 0.197), random unit-variance nodal forces; velocities at
the nodes (each node's own term its regular part) for several tolerances and α, against the
settings of tol 1e-9; max error over max velocity, time per evaluation (after JIT), grid and
cutoff; then the default's Chebyshev degree in y scaled by 1.25, 0.9 and 0.8 (``ny_factor``).  ``speed``: one velocity evaluation of the scene (membrane forces, GGEM sum, near
corrections) for N = 24, 48, 96 capsules at fixed φ_v, and one capsule in the slit against
the same capsule in free space (α from the density of its nodes, as the migrate scene
chooses it, and the default the suspension keeps); the share of the GGEM parts (local, spreading, grid solve,
gather) and of the near corrections.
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


def main():
    p = argparse.ArgumentParser()
    p.add_argument("what", choices=("accuracy", "speed"))
    a = p.parse_args()
    rows = accuracy() if a.what == "accuracy" else speed()
    commit = source_commit()
    for r in rows:
        r.update(threads=numba.get_num_threads(), commit=commit, machine=platform.node())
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
