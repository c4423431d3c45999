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
trajectory to a checkpoint every ``checkpoint_every`` strain units and at a
stop; ``Output(resume=True)`` continues it from there, refusing a checkpoint of another
configuration.  The record cadence is restored with the state, so a resumed run
takes the same steps as one that was never stopped.  :class:`CollideConfig` is the run;
:func:`bie.scenes.driver.run` runs it.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ..capsule import Capsule, check_shape
from ..errors import GeometryError
from ..flows import SimpleShear
from ..greens import Green
from ..mesh import Mesh, SeriesWriter, icosphere_level
from ..repulsion import Repulsion
from ..solver import Progress, Solver
from .base import FAR_GAP, Scene, SymmetricPair
from .driver import Output, RunConfig, SceneRun, check_positive, radius_record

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
    return Capsule(rest, cap.ca, c2 - cap.x, cap.bending, cap.radius)


@dataclasses.dataclass(frozen=True, kw_only=True)
class CollideConfig(RunConfig):
    """Two capsules brought together by unbounded shear, run until they have passed.

    Parameters
    ----------
    ca : (float, float)
        Capillary numbers (Ca₁, Ca₂) of the upper capsule (moving +x) and the lower one
        (> 0), each on its own rest radius. Required.
    offset : float
        Initial cross-stream offset δ of the centroids, in units of the reference radius a
        (> 0), whatever the radii. Required.
    radii : (float, float)
        Rest radii (r₁, r₂) of the two capsules in units of a (> 0). Default (1, 1).
    shapes : (path or None, path or None)
        Steady unbounded shapes (VTU of the shear scene) of the two capsules; None: a
        sphere. Default (None, None).
    x0 : float
        Start half-separation in x, in units of a (> 0.75 (r₁ + r₂)). Default :data:`X0` (5).
    x_end : float
        The run ends when the centroids are 2·x_end apart in x (> 0.75 (r₁ + r₂)). Default
        :data:`X_END` (5).
    symmetric : bool or None
        Solve one capsule of a point-symmetric homogeneous pair; None: where both Ca,
        radii and shapes are the same and the Green's function is free space. Default None.
    far_gap : float
        Gap between bounding spheres (in a) beyond which the partners interact through
        their nodal point forces. Default :data:`bie.scenes.base.FAR_GAP` (1).
    every : float
        Strain between records of the trajectory (> 0). Default 0.1.
    max_strain : float or None
        Strain limit; None: 4 (x0 + x_end)/δ + 20 (the relative speed is about δ).
        Default None.
    repulsion : bie.repulsion.Repulsion or None
        Short-range repulsion between the capsules. Default None.
    green : bie.greens.Green or None
        The Green's function; None: free space.  A :class:`bie.slit.PeriodicSlit` with the
        pair at height ``y_center`` is solved in full. Default None.
    y_center : float
        Height of the pair centre, where u∞ = (y − y_center) x̂ vanishes. Default 0.
    checkpoint_every : float
        Strain between checkpoints, written at the first record past each multiple
        (> 0; the steps do not depend on it). Default 1.
    nsub, bending, dt, dt_factor, scheme, quadrature
        The mesh, membrane and time stepping of :class:`bie.scenes.driver.RunConfig`.
    """

    ca: tuple[float, float]
    offset: float
    radii: tuple[float, float] = (1.0, 1.0)
    shapes: tuple[Path | None, Path | None] = (None, None)
    x0: float = X0
    x_end: float = X_END
    symmetric: bool | None = None
    far_gap: float = FAR_GAP
    every: float = 0.1
    max_strain: float | None = None
    repulsion: Repulsion | None = None
    green: Green | None = None
    y_center: float = 0.0
    checkpoint_every: float = 1.0

    def __post_init__(self):
        self._set(ca=tuple(self.ca), radii=tuple(float(r) for r in self.radii),
                  shapes=tuple(None if p is None else Path(p) for p in self.shapes))
        if len(self.ca) != 2 or len(self.shapes) != 2 or len(self.radii) != 2:
            raise ValueError(f"a collision has two capsules: ca {self.ca!r}, radii {self.radii!r}, "
                             f"shapes {self.shapes!r}")
        for name, ca in zip(("Ca1", "Ca2"), self.ca):
            check_positive(name, ca)
        for name, r in zip(("radius 1", "radius 2"), self.radii):
            check_positive(name, r)
        check_positive("offset", self.offset)
        apart = 0.75 * sum(self.radii)
        if self.x0 <= apart or self.x_end <= apart:
            raise ValueError(f"x0 and x_end must exceed 0.75 (r1 + r2) = {apart:g} (capsules must "
                             f"start apart): {self.x0}, {self.x_end}")
        if self.green is not None and self.symmetric:
            raise ValueError("the symmetric pair is a free-space solution: pass symmetric=False "
                             "with a Green's function")
        if self.symmetric and not self.same:
            raise ValueError("symmetric solution needs the same Ca, radius and shape for both capsules")
        check_positive("every", self.every)
        check_positive("checkpoint_every", self.checkpoint_every)
        if self.max_strain is not None:
            check_positive("max_strain", self.max_strain)
        super().__post_init__()

    @property
    def same(self) -> bool:
        """Whether the two capsules are alike (same Ca, radius and starting shape)."""
        return (self.ca[0] == self.ca[1] and self.radii[0] == self.radii[1]
                and self.shapes[0] == self.shapes[1])

    @property
    def solved_symmetric(self) -> bool:
        """Whether only capsule 1 is solved (``symmetric``, or by default where it can be)."""
        return (self.same and self.green is None) if self.symmetric is None else self.symmetric

    @property
    def strain_limit(self) -> float:
        """``max_strain``, or its default 4 (x0 + x_end)/δ + 20."""
        if self.max_strain is not None:
            return self.max_strain
        return 4.0 * (self.x0 + self.x_end) / self.offset + 20.0   # relative speed ≈ δ

    def checkpoint_config(self) -> dict:
        return {
            "ca": list(self.ca), "offset": self.offset, "nsub": self.nsub,
            "shapes": [str(p) if p is not None else None for p in self.shapes],
            "x0": self.x0, "x_end": self.x_end, "symmetric": self.solved_symmetric,
            "far_gap": self.far_gap, **self.stepping(), "every": self.every,
            "quadrature": dataclasses.asdict(self.quadrature), "bending": self.bending,
            "repulsion": None if self.repulsion is None else dataclasses.asdict(self.repulsion),
            "green": repr(self.green), "y_center": self.y_center, **radius_record(*self.radii)}

    @classmethod
    def _decoded(cls, record: dict) -> dict:
        record = super()._decoded(record)
        if record.get("repulsion") is not None:
            rep = record["repulsion"]
            record["repulsion"] = Repulsion(**{**rep, "walls": tuple(rep["walls"])})
        # a Green's function is kept by its repr only: one other than free space is passed in
        if record.pop("green", "None") != "None":
            raise ValueError("the checkpoint's Green's function is not free space: pass green=")
        return record

    @classmethod
    def from_checkpoint(cls, record: dict, /, **fields):
        if "green" in fields:
            record = {k: v for k, v in record.items() if k != "green"}
        return super().from_checkpoint(record, **fields)

    def scene_run(self, out: Output) -> "CollideRun":
        return CollideRun(self, out)


class CollideRun(SceneRun):
    """The collide scene in :func:`bie.scenes.driver.run`: the trajectory of both capsules
    until they are 2·x_end apart."""

    name = "collide"
    what = "collision"
    writes = frozenset({"summary", "checkpoint", "snapshots"})
    #: the scene's counters a checkpoint keeps
    COUNTERS = ("far_evaluations", "near_evaluations", "repulsion_events")

    def check(self) -> None:
        super().check()
        if self.out.resume and self.out.snapshots is not None:
            raise ValueError("snapshots cannot be continued by a resumed collision: leave them out")

    def build(self) -> Solver:
        c = self.config
        centre = (0.0, c.y_center, 0.0)
        c1 = (-c.x0, c.y_center + 0.5 * c.offset, 0.0)
        c2 = (c.x0, c.y_center - 0.5 * c.offset, 0.0)
        self.cap1 = self._capsule(0, c1)
        self.symmetric = c.solved_symmetric
        flow = SimpleShear(y0=c.y_center)
        if self.symmetric:
            self.scene = SymmetricPair(self.cap1, flow, c.quadrature, c.far_gap, center=centre,
                                       repulsion=c.repulsion)
            self.cap2 = _reflected(self.cap1, centre)
        else:
            self.cap2 = _reflected(self.cap1, centre) if c.same else self._capsule(1, c2)
            self.scene = Scene([self.cap1, self.cap2], flow, c.green, quadrature=c.quadrature,
                               far_gap=c.far_gap, repulsion=c.repulsion)
        self.y_start = np.array([self.cap1.centroid()[1], self.cap2.centroid()[1]])
        self.traj = {"strain": [], "c1": [], "c2": [], "D1": [], "D2": [], "gap": []}
        self.writer = None
        return c.solver(self.scene)

    def _capsule(self, i: int, centre) -> Capsule:
        c = self.config
        if c.shapes[i] is None:
            return Capsule.sphere(c.nsub, c.ca[i], centre, c.bending, c.radii[i])
        return Capsule.from_shape(c.shapes[i], c.ca[i], centre, c.bending, c.nsub, c.radii[i])

    def begin(self, solver: Solver, meta: dict) -> None:
        if meta:
            self.traj.update(meta["trajectory"])
            for name in self.COUNTERS:
                setattr(self.scene, name, meta["scene"][name])
        if self.out.snapshots is not None:
            cap1, cap2 = self.cap1, self.cap2
            both = Mesh(np.concatenate([cap1.x, cap2.x]),
                        np.concatenate([cap1.faces, cap2.faces + cap1.x.shape[0]]))
            self.writer = SeriesWriter(self.out.snapshots, both)
            self.writer.write(0.0, both.x)

    def both_positions(self, s: Solver):
        xs = s.positions()
        x2 = self.scene.partner(xs[0]) if self.symmetric else xs[1]
        return xs[0], x2

    @property
    def until(self) -> float:
        return self.config.strain_limit

    @property
    def label(self) -> str:
        c = self.config
        return f"collide Ca=({c.ca[0]:g},{c.ca[1]:g}) delta={c.offset:g}"

    def record(self, s: Solver) -> None:
        cap1, cap2, traj = self.cap1, self.cap2, self.traj
        x1, x2 = self.both_positions(s)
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
        if self.writer is not None:
            self.writer.write(s.t, np.concatenate([x1, x2]))

    def separation(self) -> float:
        return self.traj["c1"][-1][0] - self.traj["c2"][-1][0]

    def stops(self) -> list:
        end = 2.0 * self.config.x_end
        return [lambda s: "separated" if self.traj["strain"] and self.separation() >= end
                else None]

    def saved(self, solver: Solver) -> dict:
        return {"trajectory": self.traj,
                "scene": {name: getattr(self.scene, name) for name in self.COUNTERS}}

    def progress(self, emit, solver: Solver) -> Progress:
        c, traj, y0 = self.config, self.traj, self.y_start

        def fields(s):
            return (f"x-separation {self.separation():+.2f} (end {2 * c.x_end:g}) "
                    f"gap={traj['gap'][-1]:.3f} Delta=({traj['c1'][-1][1] - y0[0]:+.4f},"
                    f"{-(traj['c2'][-1][1] - y0[1]):+.4f})")

        return Progress(emit, self.label, self.until, fields,
                        lambda s: (self.separation() + 2 * c.x0) / (2 * c.x0 + 2 * c.x_end))

    def close(self, solver: Solver) -> None:
        if self.writer is not None:
            self.writer.close()

    def summary(self, solver: Solver, failure=None) -> dict:
        """``Delta`` [Δ₁, Δ₂], ``min_gap`` (smallest node gap), ``symmetric``, the counts of
        far- and near-field interaction evaluations, the solver's statistics, ``wall_s``
        (all sessions of the run), the trajectory (strain, centroids, D, gap) and the
        starting ``shapes`` with their Ca.  Raises GeometryError where the capsules had not
        separated by the strain limit."""
        c, scene = self.config, self.scene
        if solver.stop_reason != "separated":
            raise GeometryError(f"the capsules had not separated to {2 * c.x_end:g} after strain "
                                f"{solver.t:.1f}; raise max_strain")
        x1, x2 = self.both_positions(solver)
        delta = [float(self.cap1.centroid(x1)[1] - self.y_start[0]),
                 float(-(self.cap2.centroid(x2)[1] - self.y_start[1]))]
        shaped = any(p is not None for p in c.shapes)
        rests = (self.cap1.rest, self.cap2.rest)
        return {
            "scene": "collide",
            "ca": list(c.ca),
            "radii": list(c.radii),
            "offset": c.offset,
            "nsub": icosphere_level(self.cap1.rest.n_nodes),
            "bending": c.bending,
            "Delta": delta,
            "min_gap": float(np.min(self.traj["gap"])),
            "x0": c.x0,
            "x_end": c.x_end,
            "symmetric": bool(self.symmetric),
            "far_gap": c.far_gap,
            "repulsion": None if c.repulsion is None else dataclasses.asdict(c.repulsion),
            "repulsion_events": scene.repulsion_events,
            "far_evaluations": scene.far_evaluations,
            "near_evaluations": scene.near_evaluations,
            **solver.stats(),
            "wall_s": self.kept.wall_total(),      # all sessions of the run
            "trajectory": self.traj,
            "shapes": [None if p is None else str(p) for p in c.shapes] if shaped else None,
            "shape_ca": [None if p is None else check_shape(p, rest)
                         for p, rest in zip(c.shapes, rests)] if shaped else None,
            "commit": self.commit,
        }

    def done(self, summary: dict) -> str:
        return (f"Delta=({summary['Delta'][0]:.4f},{summary['Delta'][1]:.4f}) min gap "
                f"{summary['min_gap']:.3f} strain {summary['strain']:.1f} wall "
                f"{summary['wall_s']:.1f}s")
