"""Scene ``shear``: one capsule in unbounded simple shear u∞ = y x̂ to its steady shape.

Measures the Taylor deformation D = (L − B)/(L + B) and the inclination θ of
the equivalent ellipsoid of the volume second moment (see :mod:`bie.mesh`),
and the stresslet of the membrane forces.  For small Ca a neo-Hookean
capsule with Ca = μγ̇a/G has D = (25/12) Ca and θ → 45°
(Barthès-Biesel & Rallison 1981).  The steady shape is saved (VTU, with the
rest positions) as the starting shape of the ``migrate`` and ``collide``
scenes.
"""
from __future__ import annotations

import time

import numpy as np

from ..capsule import Capsule, write_shape
from ..flows import SimpleShear
from ..greens import free_space
from ..mesh import element_quality
from ..quadrature import QuadratureOptions
from ..solver import DT_FACTOR, Progress, Solver, dt_policy
from .base import Scene


def run_shear(ca: float, nsub: int = 2, strain: float = 10.0, dt: float | None = None,
              dt_factor: float = DT_FACTOR, scheme: str = "rk2",
              quadrature: QuadratureOptions | None = None, out=None, every: float = 0.1,
              progress=None, bending: float = 0.0) -> dict:
    """Run one capsule of capillary number ``ca`` to the strain ``strain``.

    Returns a JSON-ready summary: ``D``, ``theta_deg``, ``stresslet`` (3 × 3),
    ``D_drift`` (max − min of D over the last strain unit), ``volume_error``,
    ``volume_removed``, ``steps``, ``dt`` (the last), ``wall_s``, and the
    history of (strain, D, θ).  ``progress(message)`` receives progress lines.
    ``bending``: reduced bending modulus E_b = κ_B/(G a²) (:mod:`bie.bending`).
    """
    if not (np.isfinite(ca) and ca > 0):
        raise ValueError(f"Ca must be > 0, got {ca}")
    if not (np.isfinite(strain) and strain >= 0):
        raise ValueError(f"strain must be ≥ 0, got {strain}")
    t_start = time.perf_counter()
    cap = Capsule.sphere(nsub, ca, bending=bending)
    scene = Scene([cap], SimpleShear(), free_space(), quadrature)
    solver = Solver(scene, scheme=scheme, dt_policy=dt_policy(dt, dt_factor))
    hist = [(0.0, 0.0, 45.0)]

    def shape(s: Solver):
        hist.append((s.t, *cap.taylor(s.positions()[0])))

    solver.add_task(shape, every)
    if progress is not None:
        solver.add_task(Progress(progress, f"shear Ca={ca:g} nsub={nsub}", strain,
                                 lambda s: f"D={hist[-1][1]:.4f} theta={hist[-1][2]:.1f} deg"),
                        every)
    solver.evolve(strain)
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
        "wall_s": time.perf_counter() - t_start,
        "history": {"strain": h[:, 0].tolist(), "D": h[:, 1].tolist(),
                    "theta_deg": h[:, 2].tolist()},
    }
    if out is not None:
        write_shape(out, cap)
    return summary
