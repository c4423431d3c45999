"""Scene ``collide``: a pair collision of two capsules in unbounded simple shear.

Capsules of capillary numbers Ca₁, Ca₂ start from their steady unbounded
shapes with centroids at (−x0, +δ/2, 0) and (+x0, −δ/2, 0) in u∞ = y x̂, so
that the flow brings them together; the run ends when they have passed and
their centroids are 2·x_end apart in x.  The net cross-stream displacement of
each capsule, signed positive away from the partner, is

    Δ₁ = y₁(end) − y₁(0),   Δ₂ = −(y₂(end) − y₂(0))

(Kumar & Graham 2011, PRE 84, 066316).  Rigid spheres in Stokes flow give
Δ = 0 by reversibility; deformable capsules give Δ > 0.

A homogeneous pair (same Ca, same shape) is point-symmetric about the pair
centre at every time, so only capsule 1 is solved (:class:`SymmetricPair`).
While the bounding-sphere gap exceeds ``far_gap`` the capsules interact
through nodal point forces; nearer, through the full nearly-singular
quadrature.  The surfaces are checked at every output time: a node of one
capsule inside the other (winding number, Van Oosterom & Strackee 1983) is a
:class:`bie.errors.GeometryError`, never a silent result.

A long collision (a fine mesh at small Ca: hours) can write its solver state and
trajectory to a ``checkpoint`` every ``checkpoint_every`` strain units and at a
stop; ``resume=True`` continues it from there, refusing a checkpoint of another
configuration.  The record cadence is restored with the state, so a resumed run
takes the same steps as one that was never stopped.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from ..capsule import Capsule
from ..checkpoint import Checkpoint
from ..errors import GeometryError
from ..flows import SimpleShear
from ..mesh import Mesh, SeriesWriter, icosphere_level
from ..quadrature import QuadratureOptions
from ..solver import DT_FACTOR, Progress, Solver, dt_policy
from .base import FAR_GAP, Scene, SymmetricPair

#: default start half-separation x0 and end half-separation x_end (units of a)
X0 = 5.0
X_END = 5.0


def solid_angle_sum(points: np.ndarray, x: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Σ over triangles of the solid angle subtended at each point (4π inside, 0 outside)."""
    a = x[faces[:, 0]][None] - points[:, None]
    b = x[faces[:, 1]][None] - points[:, None]
    c = x[faces[:, 2]][None] - points[:, None]
    la, lb, lc = (np.linalg.norm(v, axis=-1) for v in (a, b, c))
    num = np.einsum("pmi,pmi->pm", a, np.cross(b, c))
    den = (la * lb * lc + np.einsum("pmi,pmi->pm", a, b) * lc
           + np.einsum("pmi,pmi->pm", a, c) * lb + np.einsum("pmi,pmi->pm", b, c) * la)
    return 2.0 * np.arctan2(num, den).sum(axis=1)


def min_gap(xa: np.ndarray, xb: np.ndarray) -> float:
    """Smallest node-to-node distance between two surfaces."""
    d2 = ((xa[:, None, :] - xb[None, :, :]) ** 2).sum(axis=-1)
    return float(np.sqrt(d2.min()))


def check_overlap(xa, fa, xb, fb, step: int, strain: float, gap: float) -> None:
    """Raise GeometryError if a node of either surface lies inside the other."""
    for (p, q, fq, name) in ((xa, xb, fb, "1 inside 2"), (xb, xa, fa, "2 inside 1")):
        omega = solid_angle_sum(p, q, fq)
        if np.any(np.abs(omega) > 2.0 * np.pi):
            raise GeometryError(
                f"step {step} (strain {strain:.4g}): capsule surfaces overlap (nodes of {name}, "
                f"min node gap {gap:.3g}); refine the mesh (nsub) or the near-field quadrature")


def _reflected(cap: Capsule, center) -> Capsule:
    """The point reflection of a capsule (rest shape too), triangles reoriented."""
    c2 = 2.0 * np.asarray(center, dtype=float)
    faces = np.ascontiguousarray(cap.faces[:, ::-1])
    rest = Mesh(-cap.rest.x, faces)
    return Capsule(rest, cap.ca, c2 - cap.x, cap.bending)


def run_collide(ca1: float, ca2: float, offset: float, nsub: int = 2, shapes=(None, None),
                x0: float = X0, x_end: float = X_END, symmetric: bool | None = None,
                far_gap: float = FAR_GAP, dt: float | None = None,
                dt_factor: float = DT_FACTOR, scheme: str = "rk2",
                quadrature: QuadratureOptions | None = None, every: float = 0.1,
                max_strain: float | None = None, snapshots=None, progress=None,
                bending: float = 0.0, repulsion=None, green=None,
                y_center: float = 0.0, checkpoint=None, checkpoint_every: float = 1.0,
                resume: bool = False) -> dict:
    """Collide capsules of Ca ``ca1`` (upper, moving +x) and ``ca2`` at offset δ = ``offset``.

    ``shapes``: steady unbounded shapes (VTU) of the two capsules, or None
    for spheres.  ``symmetric``: solve one capsule of a homogeneous pair
    (default: when Ca and shape are the same).  ``snapshots``: a ``.pvd``
    path for a ParaView series of both surfaces.  ``green``: the Green's function
    (default free space), e.g. a :class:`bie.slit.green.PeriodicSlit` with the pair at
    height ``y_center`` (the shear u∞ = (y − y_center) x̂ then has its zero
    there, as in free space; a wall-bounded pair is solved in full).
    ``checkpoint``: an ``.npz`` path for the solver state and trajectory, written every
    ``checkpoint_every`` strain (at the first record time past it), at Ctrl-C or SIGTERM
    and at the end; ``resume``: continue from it (it must exist and have been written with the same
    configuration).

    Returns ``Delta`` [Δ₁, Δ₂], ``min_gap`` (smallest node gap), ``strain``,
    ``steps``, ``wall_s``, ``symmetric``, the counts of far- and near-field
    interaction evaluations and the trajectory (strain, centroids, D, gap).
    """
    for name, ca in (("Ca1", ca1), ("Ca2", ca2)):
        if not (np.isfinite(ca) and ca > 0):
            raise ValueError(f"{name} must be > 0, got {ca}")
    if not (np.isfinite(offset) and offset > 0):
        raise ValueError(f"offset must be > 0, got {offset}")
    if x0 <= 1.5 or x_end <= 1.5:
        raise ValueError(f"x0 and x_end must exceed 1.5 (capsules must start apart): "
                         f"{x0}, {x_end}")
    if resume and snapshots is not None:
        raise ValueError("snapshots cannot be continued by a resumed collision: leave them out")
    if green is not None and symmetric:
        raise ValueError("the symmetric pair is a free-space solution: pass symmetric=False "
                         "with a Green's function")
    c1 = (-x0, y_center + 0.5 * offset, 0.0)
    c2 = (x0, y_center - 0.5 * offset, 0.0)
    cap1 = (Capsule.from_shape(shapes[0], ca1, c1, bending, nsub) if shapes[0] is not None
            else Capsule.sphere(nsub, ca1, c1, bending))
    same = ca1 == ca2 and (shapes[0] == shapes[1])
    if symmetric is None:
        symmetric = same and green is None
    if symmetric and not same:
        raise ValueError("symmetric solution needs the same Ca and shape for both capsules")
    # what a resumed run must share with the checkpoint's (the trajectory depends on it)
    ck = Checkpoint(checkpoint, checkpoint_every, {
        "ca": [ca1, ca2], "offset": offset, "nsub": nsub,
        "shapes": [str(p) if p is not None else None for p in shapes],
        "x0": x0, "x_end": x_end, "symmetric": bool(symmetric), "far_gap": far_gap,
        "dt": dt, "dt_factor": dt_factor, "scheme": scheme, "every": every,
        "quadrature": dataclasses.asdict(quadrature or QuadratureOptions()),
        "bending": bending, "repulsion": None if repulsion is None
        else dataclasses.asdict(repulsion), "green": repr(green), "y_center": y_center},
        resume, what="collision")
    flow = SimpleShear(y0=y_center)
    if symmetric:
        scene = SymmetricPair(cap1, flow, quadrature, far_gap, center=(0.0, y_center, 0.0),
                              repulsion=repulsion)
        cap2 = _reflected(cap1, (0.0, y_center, 0.0))
    else:
        if same:
            cap2 = _reflected(cap1, (0.0, y_center, 0.0))
        else:
            cap2 = (Capsule.from_shape(shapes[1], ca2, c2, bending, nsub) if shapes[1] is not None
                    else Capsule.sphere(nsub, ca2, c2, bending))
        scene = Scene([cap1, cap2], flow, green, quadrature=quadrature, far_gap=far_gap,
                      repulsion=repulsion)
    solver = Solver(scene, scheme=scheme, dt_policy=dt_policy(dt, dt_factor))
    if max_strain is None:
        max_strain = 4.0 * (x0 + x_end) / offset + 20.0   # relative speed ≈ δ
    y_start = np.array([cap1.centroid()[1], cap2.centroid()[1]])
    writer = None
    if snapshots is not None:
        both = Mesh(np.concatenate([cap1.x, cap2.x]),
                    np.concatenate([cap1.faces, cap2.faces + cap1.x.shape[0]]))
        writer = SeriesWriter(snapshots, both)
        writer.write(0.0, both.x)
    traj = {"strain": [], "c1": [], "c2": [], "D1": [], "D2": [], "gap": []}

    def both_positions(s: Solver):
        xs = s.positions()
        x2 = scene.partner(xs[0]) if symmetric else xs[1]
        return xs[0], x2

    def record(s: Solver):
        x1, x2 = both_positions(s)
        p1, p2 = cap1.centroid(x1), cap2.centroid(x2)
        gap = min_gap(x1, x2)
        if gap < 0.5:
            check_overlap(x1, cap1.faces, x2, cap2.faces, s.steps, s.t, gap)
        traj["strain"].append(s.t)
        traj["c1"].append(p1.tolist())
        traj["c2"].append(p2.tolist())
        traj["D1"].append(cap1.taylor(x1)[0])
        traj["D2"].append(cap2.taylor(x2)[0])
        traj["gap"].append(gap)
        if writer is not None:
            writer.write(s.t, np.concatenate([x1, x2]))

    def separation():
        return traj["c1"][-1][0] - traj["c2"][-1][0]

    def fields(s):
        return (f"x-separation {separation():+.2f} (end {2 * x_end:g}) gap={traj['gap'][-1]:.3f} "
                f"Delta=({traj['c1'][-1][1] - y_start[0]:+.4f},"
                f"{-(traj['c2'][-1][1] - y_start[1]):+.4f})")

    counters = ("far_evaluations", "near_evaluations", "repulsion_events")
    solver.add_task(record, every)
    meta = ck.restore(solver)
    if meta:
        traj.update(meta["trajectory"])
        for name in counters:
            setattr(scene, name, meta["scene"][name])
        solver.tasks[0].next = meta["next_record"]

    def saved(s: Solver) -> dict:
        return {"trajectory": traj, "next_record": s.tasks[0].next,
                "scene": {name: getattr(scene, name) for name in counters}}

    def record_and_save(s: Solver):
        # the checkpoint rides on the record task: no task of its own, so the steps a run
        # takes do not depend on whether it is checkpointed
        record(s)
        if ck.due(s):
            ck.save(s, saved(s))

    solver.tasks[0].fn = record_and_save
    if progress is not None:
        solver.add_task(Progress(progress, f"collide Ca=({ca1:g},{ca2:g}) delta={offset:g}",
                                 max_strain, fields,
                                 lambda s: (separation() + 2 * x0) / (2 * x0 + 2 * x_end)),
                        every)
        solver.tasks[-1].next = solver.tasks[0].next
    solver.add_stop(lambda s: "separated" if separation() >= 2.0 * x_end else None)
    try:
        with ck.guard(solver, lambda: saved(solver)):
            if resume and traj["strain"] and separation() >= 2.0 * x_end:
                solver.stop_reason = "separated"        # the checkpoint of a finished run
            else:
                solver.evolve(max_strain)
    finally:
        if writer is not None:
            writer.close()
    ck.save(solver, saved(solver))
    if solver.stop_reason != "separated":
        raise GeometryError(f"the capsules had not separated to {2 * x_end:g} after strain "
                            f"{solver.t:.1f}; raise max_strain")
    x1, x2 = both_positions(solver)
    delta = [float(cap1.centroid(x1)[1] - y_start[0]), float(-(cap2.centroid(x2)[1] - y_start[1]))]
    summary = {
        "scene": "collide",
        "ca": [ca1, ca2],
        "offset": offset,
        "nsub": icosphere_level(cap1.rest.n_nodes),
        "bending": bending,
        "Delta": delta,
        "min_gap": float(np.min(traj["gap"])),
        "x0": x0,
        "x_end": x_end,
        "symmetric": bool(symmetric),
        "far_gap": far_gap,
        "repulsion": None if repulsion is None else dataclasses.asdict(repulsion),
        "repulsion_events": scene.repulsion_events,
        "far_evaluations": scene.far_evaluations,
        "near_evaluations": scene.near_evaluations,
        **solver.stats(),
        "wall_s": ck.wall_total(),      # all sessions of the run
        "trajectory": traj,
    }
    if progress is not None:
        progress(f"collide Ca=({ca1:g},{ca2:g}) delta={offset:g}: done, "
                 f"Delta=({delta[0]:.4f},{delta[1]:.4f}) min gap {summary['min_gap']:.3f} "
                 f"strain {solver.t:.1f} wall {summary['wall_s']:.1f}s")
    return summary
