"""Contact folds of floppy capsules at nsub 2: which remedy carries a run past one.

    python benchmarks/fold_remedies.py RUN --to STRAIN [--variants base dt0.5 near range0.35 ...]
        [--threads 1] [--out results/benchmarks/fold_remedies.csv]   (a rerun adds its rows)

RUN's checkpoint (e.g. ``data/suspension/phi12_xf0.5_n24_nsub2_r0.25_strat_s5`` at strain 300,
whose continuation folded floppy capsule 3 at strain 314.9) is continued to STRAIN with the
run's own settings changed by one remedy at a time:

* ``base``: unchanged (it must meet the fold again: the run is deterministic on one thread);
* ``dtF``: time-step factor F in place of the run's (its last session's, 1 for the committed runs);
* ``near``: finer near-field quadrature (Dunavant degree 4, nearly singular below 3
  circumradii, 6 subdivision levels, against 2, 2 and 4);
* ``rangeD``, ``strengthE``: repulsion range d0 or strength ε (:mod:`bie.repulsion`);
* ``bendingB``: bending modulus B (:mod:`bie.bending`);
* ``nofold``: the solver's fold check off (the other checks stay): does the fold heal, or
  does the capsule fail another way?

Per variant: the strain reached, the folded capsule (if one folded), its species and its
nearest partner's distance, the closest approach between capsules over the continuation, the
repulsion events, steps and wall time.  The state is recorded every 0.5 strain, as the run
records it, so that the base variant takes the run's own time steps.
"""
from __future__ import annotations

import argparse
import csv
import math
import re
import time
from pathlib import Path

import numba
import numpy as np
from _common import write_csv

from bie import mesh as M
from bie.errors import BlowUp
from bie.quadrature import QuadratureOptions
from bie.scenes.suspension import closest_approach, suspension_scene
from bie.solver import DT_FACTOR, Checks, Solver, dt_policy
from margio.files import checkpoint_meta, source_commit

FINE_NEAR = QuadratureOptions(order=4, near=3.0, max_level=6)
PATTERN = re.compile(r"^(base|near|nofold|dt|range|strength|bending)([0-9.eE+-]*)$")


def run_dt_factor(meta: dict) -> float:
    """The dt factor of the run's last session (its checkpoint's history)."""
    history = meta.get("history") or [{}]
    if history[-1].get("dt") is not None:
        raise SystemExit("fold_remedies: the run used a fixed dt; only automatic dt runs are continued")
    return float(history[-1].get("dt_factor") or DT_FACTOR)


def parse_variant(name: str, cfg: dict, dt_factor: float = 1.0) -> dict:
    """The settings of one variant: the run's (``cfg``, a checkpoint config, and its
    ``dt_factor``) with one change (``dtF``: factor F in place of the run's)."""
    m = PATTERN.match(name)
    if not m or (m.group(1) in ("base", "near", "nofold")) != (m.group(2) == ""):
        raise SystemExit(f"fold_remedies: unknown variant {name!r} (base, near, nofold, dtF, "
                         f"rangeD, strengthE, bendingB)")
    kind, val = m.group(1), (float(m.group(2)) if m.group(2) else None)
    rep = list(cfg["repulsion"]) if cfg["repulsion"] else [0.1, 0.0]
    out = {"dt_factor": dt_factor, "quadrature": None, "repulsion": rep, "bending": cfg["bending"],
           "fold_check": kind != "nofold"}
    if kind == "dt":
        out["dt_factor"] = val
    elif kind == "near":
        out["quadrature"] = FINE_NEAR
    elif kind == "range":
        out["repulsion"] = [val, rep[1]]
    elif kind == "strength":
        out["repulsion"] = [rep[0], val]
    elif kind == "bending":
        out["bending"] = val
    return out


def fold_measures(x, faces) -> dict:
    """``sharpest_fold_deg``: the largest angle (degrees) between an element's normal and the
    sum of its vertices' unit normals, 90 where the solver's fold check
    (:class:`bie.mesh.SurfaceMeasures` ``min_fold`` ≤ 0) stops a run; ``min_quality``."""
    m = M.measures(x, faces)
    a = M.area_vectors(x, faces)
    n = m.node_normals[faces].sum(axis=1)
    c = (a * n).sum(axis=1) / (np.linalg.norm(a, axis=1) * np.linalg.norm(n, axis=1))
    return {"sharpest_fold_deg": float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))).max()),
            "min_quality": m.min_quality}


def continue_run(ckpt: Path, to: float, variant: dict, trace: int | None = None,
                 trace_rows: list | None = None) -> dict:
    """Continue the checkpointed suspension to strain ``to`` with the variant's settings;
    with ``trace`` (a capsule), append to ``trace_rows`` at every record its sharpest fold
    angle, element quality and nearest node of another capsule."""
    meta = checkpoint_meta(ckpt)
    cfg = meta["config"]
    scene, box, species = suspension_scene(
        tuple(cfg["ca"]), cfg["xf"], cfg["phi"], cfg["n"], cfg["confinement"], cfg["nsub"],
        cfg["seed"], bending=variant["bending"], slit_tol=cfg["slit_tol"],
        quadrature=variant["quadrature"], repulsion=tuple(variant["repulsion"]),
        start=cfg.get("start", "random"))
    solver = Solver(scene, scheme="rk2", dt_policy=dt_policy(None, variant["dt_factor"]),
                    checks=Checks(fold=variant["fold_check"]))
    solver.restore(ckpt)
    t0, steps0 = solver.t, solver.steps
    seen = {"closest": math.inf, "at": t0}

    def watch(s):
        xs = s.positions()
        gap = closest_approach(xs, box.length)[0]
        if gap < seen["closest"]:
            seen.update(closest=gap, at=s.t)
        if trace is not None:
            x, faces = xs[trace], scene.capsules[trace].faces
            others = [o for k, o in enumerate(xs) if k != trace]
            near = closest_approach([x, np.concatenate(others)], box.length)[0] if others else math.inf
            trace_rows.append({"strain": s.t, "capsule": trace, **fold_measures(x, faces),
                               "nearest_other": near})

    solver.add_task(watch, 0.5)
    solver.tasks[-1].next = (math.floor(t0 / 0.5 + 1e-9) + 1) * 0.5
    row = {"from_strain": t0, "to": to, "folded": "", "fold_species": "", "fold_strain": "", "message": ""}
    wall = time.perf_counter()
    try:
        solver.evolve(to)
    except BlowUp as e:
        c = e.capsule
        row.update(folded=c if c is not None else "?", fold_strain=solver.t,
                   fold_species=int(species[c]) if c is not None else "",
                   message=" ".join(str(e).split())[:200])
    row.update(reached=solver.t, closest=seen["closest"], closest_at=seen["at"],
               steps=solver.steps - steps0, dt_last=solver.last_dt,
               wall_s=time.perf_counter() - wall,
               repulsion_events=getattr(scene, "repulsion_events", ""))
    return row


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", type=Path, help="a suspension run folder with checkpoint.npz")
    p.add_argument("--to", type=float, required=True, help="strain to continue to")
    p.add_argument("--variants", nargs="+", default=["base"])
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--trace", type=int, default=None,
                   help="a capsule whose sharpest fold angle, quality and nearest other capsule "
                        "are written at every record to <out>_trace.csv")
    p.add_argument("--out", type=Path, default=Path("results/benchmarks/fold_remedies.csv"))
    a = p.parse_args()
    numba.set_num_threads(a.threads)
    ckpt = a.run / "checkpoint.npz"
    meta = checkpoint_meta(ckpt)
    cfg, factor = meta["config"], run_dt_factor(meta)
    # a rerun adds its variants to the CSV (replacing the rows of the same run, variant and end)
    rows = list(csv.DictReader(a.out.open())) if a.out.exists() else []
    for name in a.variants:
        rows = [r for r in rows if (r["run"], r["variant"], float(r["to"])) != (str(a.run), name, a.to)]
        v = parse_variant(name, cfg, factor)
        trace_rows = []
        row = {"run": str(a.run), "variant": name, "dt_factor": v["dt_factor"],
               "repulsion": "/".join(f"{x:g}" for x in v["repulsion"]), "bending": v["bending"],
               "quadrature": "fine" if v["quadrature"] else "default",
               **continue_run(ckpt, a.to, v, a.trace, trace_rows), "threads": a.threads,
               "commit": source_commit()}
        rows.append(row)
        print({k: (f"{x:.4g}" if isinstance(x, float) else x) for k, x in row.items()}, flush=True)
        write_csv(a.out, rows)
        if a.trace is not None and trace_rows:
            tr = a.out.with_name(a.out.stem + "_trace.csv")
            old = list(csv.DictReader(tr.open())) if tr.exists() else []
            old = [r for r in old if (r["variant"], float(r["to"])) != (name, a.to)]
            write_csv(tr, old + [{"variant": name, "to": a.to, **r} for r in trace_rows])


if __name__ == "__main__":
    main()
