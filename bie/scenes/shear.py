"""Scene ``shear``: one capsule in unbounded simple shear u∞ = y x̂ to its steady shape.

Measures the Taylor deformation D = (L − B)/(L + B) and the inclination θ of
the equivalent ellipsoid of the volume second moment (see :mod:`bie.mesh`),
and the stresslet of the membrane forces.  For small Ca a neo-Hookean
capsule with Ca = μγ̇a/G has D = (25/12) Ca and θ → 45°
(Barthès-Biesel & Rallison 1981).  The steady shape is saved (VTU, with the
rest positions) as the starting shape of the ``migrate`` and ``collide``
scenes.

A long run (a fine mesh at small Ca: hours) can keep its state in a ``checkpoint``
(:mod:`bie.checkpoint`) and continue it with ``resume=True``, also to a longer strain
than the one it was started for.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from ..capsule import Capsule, write_shape
from ..checkpoint import Checkpoint
from ..flows import SimpleShear
from ..greens import free_space
from ..mesh import element_quality
from ..quadrature import QuadratureOptions
from ..solver import DT_FACTOR, Progress, Solver, dt_policy
from .base import Scene


def run_shear(ca: float, nsub: int = 2, strain: float = 10.0, dt: float | None = None,
              dt_factor: float = DT_FACTOR, scheme: str = "rk2",
              quadrature: QuadratureOptions | None = None, out=None, every: float = 0.1,
              progress=None, bending: float = 0.0, checkpoint=None,
              checkpoint_every: float = 1.0, resume: bool = False) -> dict:
    """Run one capsule of capillary number ``ca`` to the strain ``strain``.

    Returns a JSON-ready summary: ``D``, ``theta_deg``, ``stresslet`` (3 × 3),
    ``D_drift`` (max − min of D over the last strain unit), ``volume_error``,
    ``volume_removed``, ``steps``, ``dt`` (the last), ``wall_s``, and the
    history of (strain, D, θ).  ``progress(message)`` receives progress lines.
    ``bending``: reduced bending modulus E_b = κ_B/(G a²) (:mod:`bie.bending`).
    ``checkpoint``: an ``.npz`` path for the solver state and history, written every
    ``checkpoint_every`` strain (at the first record time past it), at Ctrl-C or SIGTERM
    and at the end; ``resume``: continue from it (same configuration; ``strain`` may be
    longer).  ``wall_s`` is then the wall time of all sessions.
    """
    if not (np.isfinite(ca) and ca > 0):
        raise ValueError(f"Ca must be > 0, got {ca}")
    if not (np.isfinite(strain) and strain >= 0):
        raise ValueError(f"strain must be ≥ 0, got {strain}")
    ck = Checkpoint(checkpoint, checkpoint_every, {
        "ca": ca, "nsub": nsub, "bending": bending, "dt": dt, "dt_factor": dt_factor,
        "scheme": scheme, "every": every,
        "quadrature": dataclasses.asdict(quadrature or QuadratureOptions())},
        resume, what="shear run")
    cap = Capsule.sphere(nsub, ca, bending=bending)
    scene = Scene([cap], SimpleShear(), free_space(), quadrature)
    solver = Solver(scene, scheme=scheme, dt_policy=dt_policy(dt, dt_factor))
    hist = [(0.0, 0.0, 45.0)]

    def saved(s: Solver) -> dict:
        return {"history": hist, "next_record": s.tasks[0].next}

    def shape(s: Solver):
        hist.append((s.t, *cap.taylor(s.positions()[0])))
        # the checkpoint rides on the record task, so it does not change the steps taken
        if ck.due(s):
            ck.save(s, saved(s))

    solver.add_task(shape, every)
    meta = ck.restore(solver)
    if meta:
        if solver.t > strain + 1e-9:
            raise ValueError(f"resume: {checkpoint} is at strain {solver.t:g}, past the strain "
                             f"{strain:g} asked")
        hist[:] = [tuple(r) for r in meta["history"]]
        solver.tasks[0].next = meta["next_record"]
    if progress is not None:
        solver.add_task(Progress(progress, f"shear Ca={ca:g} nsub={nsub}", strain,
                                 lambda s: f"D={hist[-1][1]:.4f} theta={hist[-1][2]:.1f} deg"),
                        every)
        solver.tasks[-1].next = solver.tasks[0].next
    with ck.guard(solver, lambda: saved(solver)):
        if solver.t < strain:
            solver.evolve(strain)
    solver.sync()                   # the capsule's positions (a finished checkpoint takes no step)
    ck.save(solver, saved(solver))
    h = np.array(hist)
    d, th = cap.taylor()
    tail = h[h[:, 0] >= strain - 1.0 - 1e-9, 1] if strain >= 1.0 else h[:, 1]
    stats = solver.stats()
    summary = {
        "scene": "shear",
        "ca": ca,
        "nsub": nsub,
        "bending": bending,
        "D": d,
        "theta_deg": th,
        "D_drift": float(tail.max() - tail.min()),
        "stresslet": cap.stresslet().tolist(),
        **stats,
        "volume_error": stats["volume_error"][0],
        "volume_removed": stats["volume_removed"][0],
        "area_ratio": float(cap.area() / cap.area0),
        "min_quality": float(element_quality(cap.x, cap.faces).min()),
        "wall_s": ck.wall_total(),      # all sessions of the run
        "history": {"strain": h[:, 0].tolist(), "D": h[:, 1].tolist(),
                    "theta_deg": h[:, 2].tolist()},
    }
    if out is not None:
        write_shape(out, cap)
    return summary
