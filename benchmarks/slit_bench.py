"""The periodic slit (GGEM Green's function, the tabulated remainder): accuracy, cost, migration.

    python -m benchmarks slit NAME [options]      (python -m benchmarks slit NAME --help)

* ``kernel-accuracy``, ``kernel-speed``, ``kernel-floor``: the slit kernel's error against its cost,
  one scene evaluation of N = 24, 48, 96 capsules by part, and what bounds the N = 24
  evaluation from below → ``results/benchmarks/slit_{accuracy,speed,floor}.csv``;
* ``migration``: v_m in the slit against the superposed one-wall value;
* ``table-speed``, ``table-migrate``: one capsule with the tabulated remainder
  (:mod:`bie.slit.remainder_table`) against the GGEM sum and free space;
* ``pair-velocities``, ``pair-collision``: a pair in a large slit against free space (prints).
"""
from __future__ import annotations

import dataclasses
import json
import platform
import time
from pathlib import Path

import numba
import numpy as np

from bie.capsule import Capsule
from bie.flows import SimpleShear
from bie.greens import FREE_SPACE, free_space
from bie.mesh import icosphere_nodes
from bie.scenes.base import Scene
from bie.scenes.collide import CollideConfig
from bie.scenes.driver import run
from bie.scenes.migrate import MigrateConfig
from bie.slit import PeriodicSlit, SlitSettings
from bie.slit import TabulatedSlit
from margio.files import source_commit

from ._harness import append_rows, fixed_kernel_ms, write_csv

OUT = Path("results/benchmarks")
H = 2 / 0.197
#: the migrate scene's slit box, 2H
BOX = 2 * H


# --- kernel-accuracy, kernel-speed, floor --------------------------------------------------------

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


def _ns_per_operation(g, x, part: dict, smooth_ms: float, machine_ms: float) -> dict:
    """Each kernel's time per elementary operation beside the floor proxy.

    Operations: the local sum's ordered node pairs within the cutoff (minimum image in x and z)
    and its (node, mirrored node) pairs within the image cutoff (the screened wall images), the
    wall data's (wall grid point, node) pairs within the cutoff and the image cutoff (the
    same two sums at the wall points), the gather's (node, grid value) products
    (order² × (ny + 1) a node), the own-surface smooth sum's ordered node pairs (N n², each
    unordered pair's factors computed once).  The floor proxy is the
    machine kernel (``tools machine-speed``): the dense all-pairs Stokeslet of 3888 nodes, a
    vectorised loop with no lists, tables or special functions, per pair.
    """
    from scipy.spatial import cKDTree

    s = g.settings
    box = [g.lx, 4.0 * g.h, g.lz]                    # y shifted by H: it never wraps within a cutoff
    up = np.array([0.0, g.h, 0.0])
    tree = lambda p: cKDTree(np.mod(p + up, box), boxsize=box)  # noqa: E731
    nodes = tree(x)
    images = tree(np.concatenate([x * [1, -1, 1], x * [1, -1, 1] + [0, 2 * g.h, 0]]))
    walls = tree(np.concatenate(g._wall_pts))
    rci = s.image_cutoff if s.images else 0.0
    local_pairs = (int(nodes.count_neighbors(nodes, s.cutoff)) - x.shape[0]
                   + int(nodes.count_neighbors(images, rci)))
    wall_pairs = int(walls.count_neighbors(nodes, s.cutoff)) + int(walls.count_neighbors(images, rci))
    gather_ops = x.shape[0] * s.order ** 2 * (s.ny + 1)
    smooth_pairs = 24 * (x.shape[0] // 24) ** 2
    n = x.shape[0]
    return {"local_pairs": local_pairs, "ns_per_local_pair": 1e6 * part["local_ms"] / local_pairs,
            "wall_pairs": wall_pairs, "ns_per_wall_pair": 1e6 * part["wall_data_ms"] / wall_pairs,
            "gather_ops": gather_ops, "ns_per_gather_op": 1e6 * part["gather_ms"] / gather_ops,
            "own_smooth_ms": smooth_ms, "ns_per_smooth_pair": 1e6 * smooth_ms / smooth_pairs,
            "floor_ns_per_pair": 1e6 * machine_ms / (n * (n - 1))}


def floor():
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
        machine = fixed_kernel_ms(threads)
        # the far-part multirate's per-stage sum of every capsule's own smooth flow (no partners)
        offs = np.concatenate([[0], np.cumsum([xi.shape[0] for xi in xs])])
        xcat = np.ascontiguousarray(np.concatenate(xs))
        _, t_smooth = timed(lambda: g._near_smooth(xcat, f, offs, []), repeat=5)
        rows.append({"case": f"N=24 nsub 2 phi 0.12, {threads} thread(s)", "nodes": x.shape[0],
                     "slit": repr(g), "threads": threads, "ms_per_eval": 1e3 * times[k],
                     **part, "corrections_ms": corrections,
                     "spread_alone_ms": 1e3 * t_spread,
                     "ns_per_point_update": 1e9 * t_spread / pts,
                     **_ns_per_operation(g, x, part, 1e3 * t_smooth, machine),
                     "machine_kernel_ms": machine})
        print(rows[-1], flush=True)
    numba.set_num_threads(top)
    return rows


def kernel(what):
    """The command of one slit-kernel benchmark: its rows, with the threads, commit and
    machine, to ``results/benchmarks/slit_<what>.csv``."""
    def command(a):
        rows = {"accuracy": accuracy, "speed": speed, "floor": floor}[what]()
        commit = source_commit()
        for r in rows:
            r.setdefault("threads", numba.get_num_threads())
            r.update(commit=commit, machine=platform.node())
        keys = list(dict.fromkeys(k for r in rows for k in r))
        write_csv(OUT / f"slit_{what}.csv", rows, keys)
    return command


KERNEL_DOC = """Periodic-slit Green's function (GGEM): accuracy against cost, and the cost of a scene.

``kernel-accuracy``: the nodes of 24 rest spheres (nsub 2, 3888 nodes) at φ_v = 0.12 in the
box Lx = Lz = 9.08, H = 10.152 (2a/H = 0.197), random unit-variance nodal forces; velocities
at the nodes (each node's own term its regular part) for several tolerances and α, against
the settings of tol 1e-9; max error over max velocity, time per evaluation (after JIT), grid
and cutoff; then the default's Chebyshev degree in y scaled by 1.25, 0.9 and 0.8
(``ny_factor``).  ``kernel-speed``: one velocity evaluation of the scene (membrane forces,
GGEM sum, near corrections) for N = 24, 48, 96 capsules at fixed φ_v, and one capsule in the
slit against the same capsule in free space (α from the density of its nodes, as the migrate
scene chooses it, and the default the suspension keeps); the share of the GGEM parts (local,
spreading, grid solve, gather) and of the near corrections.  ``kernel-floor``: what bounds the
N = 24 evaluation from below on this machine: the grid points each source is spread to (for
α at 0.8, 1 and 1.25 of its default: the count is set by the tolerance, not by α), the
spreading's time per point update (one and two threads), every part of one scene evaluation
on one and two threads, and the machine's fixed kernel (``tools machine-speed``) in the same
batch.  Rows to ``results/benchmarks/slit_accuracy.csv``, ``slit_speed.csv``,
``slit_floor.csv``.
"""


# --- migration -----------------------------------------------------------------------------------

def migration_args(p):
    p.add_argument("--ca", type=float, default=0.2)
    p.add_argument("--y0", type=float, nargs="+", default=[1.5, 2.0, 3.0, 4.0])
    p.add_argument("--nsub", type=int, default=2)
    p.add_argument("--confinement", type=float, default=0.197)
    p.add_argument("--box-factor", type=float, default=2.0, help="box = factor · H")
    p.add_argument("--no-wall", action="store_true", help="slit runs only")


def migration(a):
    """Slit migration v_m(y0) against the superposed two-wall value v_w(y0) − v_w(H − y0).

    Writes ``results/benchmarks/slit_migrate/*.json`` (one migrate summary per run, reused by a
    rerun) and appends a row per height to ``results/benchmarks/slit_migration.csv``: Ca, nsub,
    y0, box, v_m slit, v_w(y0), v_w(H − y0), superposed, relative correction, wall times.
    Run on one thread (``NUMBA_NUM_THREADS=1``) for the committed rows.
    """
    H = 2.0 / a.confinement
    runs = OUT / "slit_migrate"
    runs.mkdir(parents=True, exist_ok=True)
    def migrate(tag, **kw):
        path = runs / f"{tag}.json"
        if path.exists():
            return json.loads(path.read_text())
        t = time.perf_counter()
        s = run(MigrateConfig(ca=a.ca, nsub=a.nsub, **kw))
        s.pop("history")
        s["wall_s"] = time.perf_counter() - t
        path.write_text(json.dumps(s, indent=1))
        print(tag, s["vm"], f"{s['wall_s']:.0f} s", flush=True)
        return s

    rows = []
    for y0 in a.y0:
        box = a.box_factor * H
        sl = migrate(f"slit_ca{a.ca}_n{a.nsub}_y{y0}_L{box:.1f}", y0=y0, geometry="slit",
                     confinement=a.confinement, box=box)
        row = {"ca": a.ca, "nsub": a.nsub, "y0": y0, "H": H, "box": box, "vm_slit": sl["vm"],
               "slit_converged": sl["converged"], "slit_wall_s": sl["wall_s"]}
        if not a.no_wall:
            lo = migrate(f"wall_ca{a.ca}_n{a.nsub}_y{y0}", y0=y0)
            hi = migrate(f"wall_ca{a.ca}_n{a.nsub}_y{H - y0:.4f}", y0=H - y0)
            sup = lo["vm"] - hi["vm"]
            row.update(vw_y0=lo["vm"], vw_H_minus_y0=hi["vm"], vm_superposed=sup,
                       correction=(sl["vm"] - sup) / sup,
                       wall_converged=bool(lo["converged"] and hi["converged"]),
                       wall_s=lo["wall_s"] + hi["wall_s"])
        rows.append(row)
        print(json.dumps(row), flush=True)
    append_rows(OUT / "slit_migration.csv", rows, sorted({k for r in rows for k in r}))


# --- table-speed, table-migrate ------------------------------------------------------------------

def _median_ms(fun, reps):
    fun()
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        fun()
        times.append(time.perf_counter() - t)
    return 1000 * float(np.median(times))


def table_speed_args(p):
    p.add_argument("--y0", type=float, nargs="+", default=[1.25, 2.0, 5.0])
    p.add_argument("--degree", type=int, nargs="+", default=[5, 6, 8])
    p.add_argument("--reps", type=int, default=40)


def table_speed(a):
    """One capsule in the periodic slit: the tabulated remainder (bie.slit.remainder_table) against the GGEM.

    One nsub-2 capsule (Ca 0.2, its sphere stretched 1.15 × 0.9 × 1 so that it carries
    membrane forces) in the migrate scene's box (2H, α from its node density), per height: ms
    per velocity evaluation (median of ``--reps`` after a warm-up) in free space, through the
    GGEM sum (tol 1e-4) and through the table (tol 1e-4, each degree), one batch; the table's
    build time; each one's largest velocity error against the GGEM at tol 1e-8, relative to
    the largest induced velocity.  Rows to ``results/benchmarks/slit_table_speed.csv``.
    """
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


def table_migrate_args(p):
    p.add_argument("--ca", type=float, nargs="+", default=[0.2, 0.5])
    p.add_argument("--y0", type=float, nargs="+", default=[1.5, 2.0, 3.0, 4.0])
    p.add_argument("--ref-tol", type=float, default=1e-6)


def table_migrate(a):
    """``python -m bie migrate --geometry slit`` with the table, the GGEM sum and a reference.

    Per Ca and height (nsub 2, the defaults) with the table, with the GGEM sum, and with the
    GGEM at ``--ref-tol`` (1e-6) as the reference: v_m of each, their relative differences,
    wall times, steps, table builds.  Rows to ``results/benchmarks/slit_table_migrate.csv``.
    """
    rows = []
    for ca in a.ca:
        for y0 in a.y0:
            row = {"ca": ca, "y0": y0, "nsub": 2}
            for tag, kw in (("table", dict(slit_method="table")),
                            ("ggem", dict(slit_method="ggem")),
                            ("ref", dict(slit_method="ggem", slit_tol=a.ref_tol))):
                t = time.perf_counter()
                s = run(MigrateConfig(ca=ca, y0=y0, nsub=2, geometry="slit", **kw))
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


# --- pair-velocities, pair-collision -------------------------------------------------------------

PAIR_DOC = """A capsule pair in a large periodic slit against free space (near-pair corrections).

``pair-velocities``: two deformed Ca 0.5 capsules at mid-height of a 45³ slit box (α 0.5,
tol 1e-4), centres (∓dx/2, H/2 ± 0.5, 0) for dx = 2.3, 3, 4.5, 7 at nsub 1 and 2; the pair-
induced lateral velocity of capsule 1 (its centroid v_y in the pair minus alone) in the slit
and in free space, and the largest nodal velocity difference.  Far from the walls and images
the two must agree (the walls are 22a away).  ``pair-collision``: the symmetric free-space
collision against the same pair in 30³ and 45³ slit boxes (tol 1e-3), x0 = x_end = 3.
Both print their figures.
"""


def pair_velocities(a=None):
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


def pair_collision(a=None):
    free = run(CollideConfig(ca=(0.5, 0.5), offset=1.0, nsub=1, x0=3.0, x_end=3.0))["Delta"][0]
    print(f"free space: Δ = {free:.5f}")
    for L, alpha in ((30.0, 0.6), (45.0, 0.5)):
        g = PeriodicSlit(L, L, L, settings=SlitSettings.for_tolerance(L, L, L, 1e-3, alpha=alpha))
        t = time.perf_counter()
        d = run(CollideConfig(ca=(0.5, 0.5), offset=1.0, nsub=1, x0=3.0, x_end=3.0, green=g,
                              y_center=L / 2, symmetric=False))["Delta"]
        print(f"slit {L:g}³: Δ = {d[0]:.5f}, {d[1]:.5f} ({(d[0] - free) / free:+.2%}), "
              f"{time.perf_counter() - t:.0f} s", flush=True)


def _none(p):
    """A command without options."""


#: name → (arguments, command, one line of help[, description])
COMMANDS = {
    "kernel-accuracy": (_none, kernel("accuracy"), "slit-kernel error against cost by tolerance, α, "
                        "Chebyshev degree (24 spheres)", KERNEL_DOC),
    "kernel-speed": (_none, kernel("speed"), "one scene evaluation, N = 24/48/96 and one capsule, "
                     "by GGEM part", KERNEL_DOC),
    "kernel-floor": (_none, kernel("floor"), "what bounds the N = 24 evaluation: points per source, ns per "
              "point, parts on 1 and 2 threads", KERNEL_DOC),
    "migration": (migration_args, migration, "v_m in the slit against the superposed one-wall value"),
    "table-speed": (table_speed_args, table_speed,
                    "one capsule: the tabulated remainder against the GGEM sum and free space"),
    "table-migrate": (table_migrate_args, table_migrate,
                      "v_m with the table, the GGEM sum and a tol-1e-6 reference"),
    "pair-velocities": (_none, pair_velocities, "a static pair's induced velocity, slit against "
                        "free space (prints)", PAIR_DOC),
    "pair-collision": (_none, pair_collision, "a pair collision's Δ in 30³ and 45³ slit boxes "
                       "against free space (prints)", PAIR_DOC),
}
