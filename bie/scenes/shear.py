"""Scene ``shear``: one capsule in unbounded simple shear u∞ = y x̂ to its steady shape.

Measures the Taylor deformation D = (L − B)/(L + B) and the inclination θ of
the equivalent ellipsoid of the volume second moment (see :mod:`bie.mesh`),
and the stresslet of the membrane forces.  For small Ca a neo-Hookean
capsule with Ca = μγ̇a/G has D = (25/12) Ca and θ → 45°
(Barthès-Biesel & Rallison 1981).  The steady shape is saved (VTU, with the
rest positions) as the starting shape of the ``migrate`` and ``collide``
scenes.

A long run (a fine mesh at small Ca: hours) can keep its state in a checkpoint
(:mod:`bie.checkpoint`) and continue it with ``Output(resume=True)``, also to a longer
strain than the one it was started for.  :class:`ShearConfig` is the run;
:func:`bie.scenes.driver.run` runs it.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from ..capsule import Capsule, write_shape
from ..flows import SimpleShear
from ..greens import free_space
from ..mesh import element_quality
from ..solver import Progress, Solver
from .base import Scene
from .driver import Output, RunConfig, SceneRun, check_positive, radius_record


@dataclasses.dataclass(frozen=True, kw_only=True)
class ShearConfig(RunConfig):
    """One capsule in unbounded shear, run to the strain ``strain``.

    Parameters
    ----------
    ca : float
        Capillary number Ca = μγ̇r/G on the capsule's own rest radius r (> 0). Required.
    radius : float
        Rest radius r in units of the reference radius a (> 0). Default 1.
    strain : float
        Strain γ̇t to run to (≥ 0). Default 10.
    every : float
        Strain between records of D and θ (> 0). Default 0.1.
    checkpoint_every : float
        Strain between checkpoints, written at the first record past each multiple
        (> 0; the steps do not depend on it). Default 1.
    nsub, bending, dt, dt_factor, scheme, quadrature
        The mesh, membrane and time stepping of :class:`bie.scenes.driver.RunConfig`.
    """

    ca: float
    radius: float = 1.0
    strain: float = 10.0
    every: float = 0.1
    checkpoint_every: float = 1.0

    def __post_init__(self):
        check_positive("Ca", self.ca)
        check_positive("radius", self.radius)
        check_positive("strain", self.strain, strict=False)
        check_positive("every", self.every)
        check_positive("checkpoint_every", self.checkpoint_every)
        super().__post_init__()

    def checkpoint_config(self) -> dict:
        return {"ca": self.ca, "nsub": self.nsub, "bending": self.bending, **self.stepping(),
                "every": self.every, "quadrature": dataclasses.asdict(self.quadrature),
                **radius_record(self.radius)}

    def scene_run(self, out: Output) -> "ShearRun":
        return ShearRun(self, out)


class ShearRun(SceneRun):
    """The shear scene in :func:`bie.scenes.driver.run`: the history of (strain, D, θ)."""

    name = "shear"
    what = "shear run"
    writes = frozenset({"summary", "checkpoint", "shape"})

    def build(self) -> Solver:
        c = self.config
        self.cap = Capsule.sphere(c.nsub, c.ca, bending=c.bending, radius=c.radius)
        self.hist = [(0.0, 0.0, 45.0)]
        return c.solver(Scene([self.cap], SimpleShear(), free_space(), c.quadrature))

    def begin(self, solver: Solver, meta: dict) -> None:
        if meta:
            if solver.t > self.config.strain + 1e-9:
                raise ValueError(f"resume: {self.out.checkpoint} is at strain {solver.t:g}, past "
                                 f"the strain {self.config.strain:g} asked")
            self.hist[:] = [tuple(r) for r in meta["history"]]

    @property
    def until(self) -> float:
        return self.config.strain

    @property
    def label(self) -> str:
        return f"shear Ca={self.config.ca:g} nsub={self.config.nsub}"

    def record(self, solver: Solver) -> None:
        self.hist.append((solver.t, *self.cap.taylor(solver.positions()[0])))

    def saved(self, solver: Solver) -> dict:
        return {"history": self.hist}

    def progress(self, emit, solver: Solver) -> Progress:
        return Progress(emit, self.label, self.until,
                        lambda s: f"D={self.hist[-1][1]:.4f} theta={self.hist[-1][2]:.1f} deg")

    def summary(self, solver: Solver, failure=None) -> dict:
        """``D``, ``theta_deg``, ``stresslet`` (3 × 3), ``D_drift`` (max − min of D over the
        last strain unit), volume and area diagnostics, the solver's statistics, ``wall_s``
        (all sessions of the run) and the history of (strain, D, θ)."""
        c, cap = self.config, self.cap
        h = np.array(self.hist)
        d, th = cap.taylor()
        tail = h[h[:, 0] >= c.strain - 1.0 - 1e-9, 1] if c.strain >= 1.0 else h[:, 1]
        stats = solver.stats()
        return {
            "scene": "shear",
            "ca": c.ca,
            "radius": c.radius,
            "nsub": c.nsub,
            "bending": c.bending,
            "D": d,
            "theta_deg": th,
            "D_drift": float(tail.max() - tail.min()),
            "stresslet": cap.stresslet().tolist(),
            **stats,
            "volume_error": stats["volume_error"][0],
            "volume_removed": stats["volume_removed"][0],
            "area_ratio": float(cap.area() / cap.area0),
            "min_quality": float(element_quality(cap.x, cap.faces).min()),
            "wall_s": self.kept.wall_total(),      # all sessions of the run
            "history": {"strain": h[:, 0].tolist(), "D": h[:, 1].tolist(),
                        "theta_deg": h[:, 2].tolist()},
            "commit": self.commit,
        }

    def finish(self, solver: Solver) -> list:
        if self.out.shape is None:
            return []
        write_shape(self.out.shape, self.cap)
        return [self.out.shape]
