"""Figures of the migrate and collide scenes (the numbers quoted in the issue notes).

    python benchmarks/bie_scenes.py migration   # v_m(y0), far-field ratio, nsub 2 vs 3
    python benchmarks/bie_scenes.py collision   # Δ^{ss,ff,sf,fs} at δ = 0.25..1, nsub 2 vs 3
    python benchmarks/bie_scenes.py timing      # one migration point, one homogeneous collision
    python benchmarks/bie_scenes.py rigid       # nearly rigid pair: --ca 0.005 0.01 --nsub 3 --bending E_b
    python benchmarks/bie_scenes.py rigid-summary  # its mesh convergence per Ca (+ figure)
    python benchmarks/bie_scenes.py resolution  # table δ grid vs its refinement (linear interp.)

Results are printed and written as CSV under results/benchmarks/.
"""
import argparse
import time
from pathlib import Path

import numpy as np
from _common import richardson, write_csv

from bie.errors import GeometryError
from margio.files import source_commit
from bie.scenes import collide as C
from bie.scenes import migrate as MG
from bie.scenes.shear import run_shear
from hmc.tables import collision_curve

OUT = Path("results/benchmarks")
CA = {"s": 0.2, "f": 0.5}


def shape(ca, nsub, folder=OUT / "shapes"):
    path = folder / f"Ca{ca}_n{nsub}.vtu"
    if not path.exists():
        s = run_shear(ca, nsub=nsub, strain=10.0, out=path)
        (path.with_suffix(".syy")).write_text(repr(s["stresslet"][1][1]))
    return path, float(path.with_suffix(".syy").read_text())


def write(name, rows):
    write_csv(OUT / name, rows)


def migration():
    rows = []
    for sp, ca in CA.items():
        for nsub, heights in ((2, (1.5, 2.0, 3.0, 4.0, 5.0)), (3, (2.0,))):
            path, syy = shape(ca, nsub)
            for y0 in heights:
                r = MG.run_migrate(ca, y0, nsub=nsub, shape=path)
                row = {"species": sp, "ca": ca, "nsub": nsub, "y0": y0, "vm": r["vm"],
                       "vm_spread": r["vm_spread"], "far_field": float(MG.far_field_velocity(y0, syy)),
                       "ratio": r["vm"] / float(MG.far_field_velocity(y0, syy)),
                       "strain": r["strain"], "converged": r["converged"], "wall_s": r["wall_s"]}
                rows.append(row)
                print(row, flush=True)
    write("migration_points.csv", rows)


def _pair(a, b, delta, nsub, **kw):
    pa, _ = shape(CA[a], nsub)
    pb, _ = shape(CA[b], nsub)
    return C.run_collide(CA[a], CA[b], delta, nsub=nsub, shapes=(pa, pb), **kw)


def collision():
    rows = []
    for nsub, offsets in ((2, (0.25, 0.5, 0.75, 1.0)), (3, (0.5,))):
        for d in offsets:
            ss = _pair("s", "s", d, nsub)
            ff = _pair("f", "f", d, nsub)
            sf = _pair("s", "f", d, nsub)
            row = {"nsub": nsub, "delta": d, "ss": ss["Delta"][0], "ff": ff["Delta"][0],
                   "sf": sf["Delta"][0], "fs": sf["Delta"][1],
                   "order_fs<ff<ss<sf": sf["Delta"][1] < ff["Delta"][0] < ss["Delta"][0] < sf["Delta"][0],
                   "min_gap_ss": ss["min_gap"], "min_gap_sf": sf["min_gap"],
                   "wall_s": ss["wall_s"] + ff["wall_s"] + sf["wall_s"]}
            rows.append(row)
            print(row, flush=True)
    write("collision_points.csv", rows)


def timing():
    rows = []
    path, _ = shape(0.2, 2)
    MG.run_migrate(0.2, 2.0, nsub=2, shape=path, max_strain=6.0)       # JIT warm-up
    t = time.perf_counter()
    r = MG.run_migrate(0.2, 2.0, nsub=2, shape=path)
    rows.append({"case": "migrate Ca0.2 y0=2 nsub2", "wall_s": time.perf_counter() - t,
                 "strain": r["strain"], "steps": r["steps"]})
    for sym in (True, False):
        t = time.perf_counter()
        r = C.run_collide(0.2, 0.2, 0.5, nsub=2, shapes=(path, path), symmetric=sym)
        rows.append({"case": f"collide ss delta=0.5 nsub2 {'symmetric' if sym else 'full'}",
                     "wall_s": time.perf_counter() - t, "strain": r["strain"], "steps": r["steps"]})
    for row in rows:
        print(row)
    print(f"symmetric speed-up: {rows[2]['wall_s'] / rows[1]['wall_s']:.2f}x")
    write("scene_timing.csv", rows)


def rigid(nsub=2, deltas=(1.0, 2.0), ca=0.005, bending=0.0, quadrature=None, out=None,
          dt_factor=None, checkpoints=None):
    """A nearly rigid symmetric pair (x0 = x_end = 3): Δ, closest approach, contact deformation.

    Rows are appended to ``out`` (default rigid_pair_n<nsub>.csv) as each run ends, and
    a rerun skips the (Ca, δ, nsub, E_b, quadrature) rows already there.  Recorded:
    Δ, the smallest node gap (film thickness, an upper bound on the surface gap) and the
    strain at which it occurs, Taylor D before contact (strain 1) and its maximum during
    the collision (the flattening), steps, wall time.  ``checkpoints``: a folder for each
    run's solver state (every strain unit); a run whose checkpoint is there continues from
    it (an nsub-4 pass takes hours), and its wall time is then the sum over the sessions.
    """
    import csv

    from bie.quadrature import QuadratureOptions

    q = quadrature or QuadratureOptions()
    path = OUT / (out or f"rigid_pair_n{nsub}.csv")
    from bie.solver import DT_FACTOR

    dt_factor = dt_factor or DT_FACTOR
    key = lambda r: (float(r["ca"]), float(r["delta"]), int(r["nsub"]), float(r["bending"]),  # noqa: E731
                     int(r["order"]), float(r["near"]), int(r["max_level"]),
                     float(r.get("dt_factor") or DT_FACTOR))
    have = set()
    if path.is_file():
        with open(path) as fh:
            have = {key(r) for r in csv.DictReader(fh)}
    for delta in deltas:
        row = {"ca": ca, "delta": delta, "nsub": nsub, "bending": bending, "order": q.order,
               "near": q.near, "max_level": q.max_level, "dt_factor": dt_factor,
               "commit": source_commit()}
        if key(row) in have:
            print(f"skip {row}: in {path}")
            continue
        seen = {"gap": np.inf}

        def progress(m):
            # the gap of the last progress line: what a run that fails in contact reached
            if "gap=" in m:
                seen["gap"] = min(seen["gap"], float(m.split("gap=")[1].split()[0]))
            print(m, flush=True)

        t0 = time.perf_counter()
        ckpt = None
        if checkpoints is not None:
            ckpt = Path(checkpoints) / (f"ca{ca:g}_d{delta:g}_n{nsub}_eb{bending:g}_o{q.order}"
                                        f"_near{q.near:g}_l{q.max_level}_f{dt_factor:g}.npz")
            if ckpt.is_file():
                print(f"continuing from {ckpt}", flush=True)
        try:
            r = C.run_collide(ca, ca, delta, nsub=nsub, x0=3.0, x_end=3.0, quadrature=q,
                              bending=bending, dt_factor=dt_factor, progress=progress,
                              checkpoint=ckpt, resume=ckpt is not None and ckpt.is_file())
        except GeometryError as e:     # a contact the mesh cannot hold: a row, not a crash
            row.update(Delta="", min_gap=seen["gap"], failure=str(e),
                       wall_s=round(time.perf_counter() - t0, 1))
        else:
            tr = r["trajectory"]
            t, gap, d1 = (np.asarray(tr[k]) for k in ("strain", "gap", "D1"))
            k = int(np.argmin(gap))
            row.update(Delta=r["Delta"][0], min_gap=r["min_gap"], strain_at_min_gap=float(t[k]),
                       D_before=float(d1[np.searchsorted(t, 1.0)]), D_max=float(d1.max()),
                       D_at_min_gap=float(d1[k]), steps=r["steps"], wall_s=round(r["wall_s"], 1),
                       failure="")
        print(row, flush=True)
        old = []
        if path.is_file():
            with open(path) as fh:
                old = list(csv.DictReader(fh))
        fields = list(dict.fromkeys([k for r in old for k in r] + list(row)))
        write_csv(path, [{k: r.get(k, "") for k in fields} for r in old + [row]])


def resolution(pairs=("ss", "ff", "sf"), coarse=(0.25, 0.5, 1.0, 1.5, 2.0, 2.5),
               probes=(0.125, 0.375, 0.75, 1.25), nsub=2, coarse_runs=None):
    """Linear interpolation of the coarse δ grid (the fast preset's) against runs at probe δ.

    The interpolant is hmc's (:func:`hmc.tables.collision_curve`: linear below the
    first offset down to δ = 0), so the check is of the model the sampler sees.
    ``coarse_runs``: a workflow's results/bie/collide folder to take the coarse
    runs from (pair/d<δ>.json) instead of recomputing them.
    """
    import json

    rows = []
    for p in pairs:
        vals = {}
        for d in sorted(set(coarse) | set(probes)):
            f = Path(coarse_runs or "/nonexistent") / p / f"d{d:g}.json"
            vals[d] = (json.loads(f.read_text())["Delta"] if f.exists()
                       else _pair(p[0], p[1], d, nsub)["Delta"])
        for k, name in ((0, p), (1, p[::-1])):
            if k == 1 and p[0] == p[1]:
                continue
            vc = np.array([vals[d][k] for d in coarse])
            for d in probes:
                interp = float(collision_curve(np.array(coarse, float), vc, 2.5)(d))
                rows.append({"pair": name, "delta": d, "computed": vals[d][k], "interp": interp,
                             "diff": abs(vals[d][k] - interp)})
                print(rows[-1], flush=True)
    write("collision_resolution.csv", rows)


def rigid_levels(path=Path("data/benchmarks/rigid_pair.csv"), bending=1e-4, delta=1.0) -> dict:
    """The nearly rigid pair's passes that finished with the default quadrature and dt factor,
    as {(Ca, nsub): CSV row}; two rows for one (Ca, nsub) are refused."""
    import csv

    from bie.quadrature import QuadratureOptions
    from bie.solver import DT_FACTOR

    q = QuadratureOptions()
    levels = {}
    with open(path) as fh:
        for r in csv.DictReader(fh):
            if (float(r["bending"]) != bending or float(r["delta"]) != delta or r["failure"]
                    or int(r["order"]) != q.order or float(r["near"]) != q.near
                    or int(r["max_level"]) != q.max_level
                    or float(r["dt_factor"] or DT_FACTOR) != DT_FACTOR):
                continue
            key = (float(r["ca"]), int(r["nsub"]))
            if key in levels:
                raise ValueError(f"{path}: two rows for Ca {key[0]:g} at nsub {key[1]}")
            levels[key] = r
    return levels


def rigid_summary(path=Path("data/benchmarks/rigid_pair.csv"), bending=1e-4, delta=1.0, figure=True):
    """The mesh convergence of the nearly rigid pair, per Ca, from its stored rows.

    For each Ca with passes at nsub 2, 3 and 4 (default quadrature, dt factor 0.5, no
    failure): Δ and the smallest node gap at each level, the observed order p and the
    Richardson limit (:func:`_common.richardson`: the edge halves with each level), and
    over the converged Ca the power law Δ∞ ∝ Ca^q (least squares in log-log).  Ca with
    fewer levels are listed with their levels only.  Writes rigid_pair_summary.csv and
    (``figure``) rigid_pair_convergence.png under results/benchmarks/; returns the rows.
    """
    levels = {k: (float(r["Delta"]), float(r["min_gap"]))
              for k, r in rigid_levels(path, bending, delta).items()}
    out = []
    for ca in sorted({c for c, _ in levels}, reverse=True):
        have = sorted(n for c, n in levels if c == ca)
        row = {"ca": ca, "levels": " ".join(map(str, have))}
        for n in (2, 3, 4):
            row[f"Delta_n{n}"], row[f"gap_n{n}"] = levels.get((ca, n), (float("nan"),) * 2)
        if {2, 3, 4} <= set(have):
            dl, p, err = richardson([row[f"Delta_n{n}"] for n in (2, 3, 4)])
            gl, pg, _ = richardson([row[f"gap_n{n}"] for n in (2, 3, 4)])
            row.update(Delta_limit=dl, order=p, Delta_error=err, gap_limit=gl, gap_order=pg)
        else:
            row.update(Delta_limit=float("nan"), order=float("nan"), Delta_error=float("nan"),
                       gap_limit=float("nan"), gap_order=float("nan"))
        out.append(row)
        print(", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in row.items()))
    conv = [r for r in out if np.isfinite(r["Delta_limit"])]
    if len(conv) >= 2:
        slope = np.polyfit(np.log([r["ca"] for r in conv]), np.log([r["Delta_limit"] for r in conv]), 1)[0]
        gslope = np.polyfit(np.log([r["ca"] for r in conv]), np.log([r["gap_limit"] for r in conv]), 1)[0]
        print(f"converged Ca {[r['ca'] for r in conv]}: Delta_limit ~ Ca^{slope:.3f}, "
              f"gap_limit ~ Ca^{gslope:.3f}")
    write("rigid_pair_summary.csv", out)
    if figure:
        _rigid_figure(out, OUT / "rigid_pair_convergence.png")
    return out


def _rigid_figure(rows, png):
    """Δ and the film against the edge length squared (per Ca), and the limits against Ca."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(12, 3.6), constrained_layout=True)
    h2 = {n: 4.0 ** (2 - n) for n in (2, 3, 4)}          # (edge / edge at nsub 2)^2
    for r in rows:
        for a, key in ((ax[0], "Delta"), (ax[1], "gap")):
            x = [h2[n] for n in (2, 3, 4) if np.isfinite(r[f"{key}_n{n}"])]
            y = [r[f"{key}_n{n}"] for n in (2, 3, 4) if np.isfinite(r[f"{key}_n{n}"])]
            line, = a.plot(x, y, "o-", label=f"Ca {r['ca']:g}")
            if np.isfinite(r[f"{key}_limit"]):
                a.plot([0.0], [r[f"{key}_limit"]], "*", ms=10, color=line.get_color())
    ax[0].set(xlabel="(edge / edge at nsub 2)²", ylabel="Δ(δ = 1) / a",
              title="Δ against the mesh (★ Richardson)")
    ax[1].set(xlabel="(edge / edge at nsub 2)²", ylabel="min node gap / a", title="the film")
    ax[0].legend(fontsize=8)
    conv = [r for r in rows if np.isfinite(r["Delta_limit"])]
    ca = [r["ca"] for r in rows]
    ax[2].loglog(ca, [r["Delta_n3"] for r in rows], "s--", mfc="none", label="Δ nsub 3")
    ax[2].loglog(ca, [r["gap_n3"] for r in rows], "^--", mfc="none", label="gap nsub 3")
    if conv:
        ax[2].loglog([r["ca"] for r in conv], [r["Delta_limit"] for r in conv], "*-", ms=10, label="Δ limit")
        ax[2].loglog([r["ca"] for r in conv], [r["gap_limit"] for r in conv], "*-", ms=10, label="gap limit")
    ax[2].set(xlabel="Ca", ylabel="/ a", title="against Ca")
    ax[2].legend(fontsize=8)
    fig.savefig(png, dpi=120)
    plt.close(fig)
    print(f"wrote {png}")


if __name__ == "__main__":
    p = argparse.ArgumentParser()
    p.add_argument("part", choices=["migration", "collision", "timing", "rigid", "rigid-summary",
                                    "resolution"])
    p.add_argument("--coarse-runs", default=None, help="resolution: reuse a workflow's collide runs")
    p.add_argument("--coarse", type=float, nargs="+", default=None, help="resolution: the table's offsets")
    p.add_argument("--probes", type=float, nargs="+", default=None, help="resolution: offsets to check")
    p.add_argument("--nsub", type=int, default=2, help="rigid: mesh level")
    p.add_argument("--deltas", type=float, nargs="+", default=[1.0, 2.0], help="rigid: offsets")
    p.add_argument("--ca", type=float, nargs="+", default=[0.005], help="rigid: capillary numbers")
    p.add_argument("--bending", type=float, default=0.0, help="rigid: E_b")
    p.add_argument("--order", type=int, default=2, help="rigid: Dunavant degree")
    p.add_argument("--near", type=float, default=2.0, help="rigid: nearly-singular threshold")
    p.add_argument("--max-level", type=int, default=4, help="rigid: subdivision levels")
    p.add_argument("--out", default=None, help="rigid: CSV name under results/benchmarks")
    p.add_argument("--dt-factor", type=float, default=None, help="rigid: automatic-dt factor")
    p.add_argument("--checkpoints", type=Path, default=None,
                   help="rigid: folder of the runs' checkpoints (a rerun continues them)")
    a = p.parse_args()
    if a.part == "resolution":
        kw = {k: tuple(v) for k, v in (("coarse", a.coarse), ("probes", a.probes)) if v}
        resolution(coarse_runs=a.coarse_runs, **kw)
    elif a.part == "rigid":
        from bie.quadrature import QuadratureOptions

        q = QuadratureOptions(order=a.order, near=a.near, max_level=a.max_level)
        for ca in a.ca:
            rigid(a.nsub, a.deltas, ca, a.bending, q, a.out, a.dt_factor, a.checkpoints)
    elif a.part == "rigid-summary":
        rigid_summary(bending=a.bending or 1e-4)
    else:
        globals()[a.part]()
