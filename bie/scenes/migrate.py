"""Scene ``migrate``: one capsule above a no-slip wall in shear → migration velocity v_w(y).

The capsule starts from the steady unbounded shape of its Ca with centroid
at height y0 above the wall y = 0 in u∞ = y x̂ (Blake 1971 kernel).  Since
migration is slow (|v_w| ≪ γ̇a) compared with the shape relaxation, the
velocity is measured quasi-statically at fixed height: after every step the
capsule is translated back to y_c = y0 (a rigid shift, which leaves the
membrane forces unchanged), so the shape settles to its steady form at that
height.  The centroid velocity normal to the wall is the shift removed per
unit time,

    v_c = Σ_steps (y_c after the step − y0) / Δt_output,

i.e. the displacement the time integrator actually produced, averaged over
each output interval (no extra velocity evaluation).  After a transient of
``transient`` strain units, v_w is the mean of v_c over a sliding window of
``window`` strain units; the run stops as soon as two consecutive windows
agree within ``tol`` (relative), or at ``max_strain``.

The slit table v_m(y) built from these runs is :func:`bie.tables.migration_table`.
:class:`MigrateConfig` is the run; :func:`bie.scenes.driver.run` runs it.

``geometry="slit"`` puts the capsule in the periodic slit instead (walls y = 0
at rest and y = H = 2/confinement moving at γ̇H, so u∞ = y x̂ is the same;
box L × H × L, Green's function :class:`bie.slit.green.PeriodicSlit`): the measured
velocity is then v_m(y0) itself, with both walls and their interaction, and no
superposition is needed.  ``slit_method="table"`` (the default) takes the smooth
remainder of that Green's function from a Chebyshev table about the capsule
(:class:`bie.slit.remainder_table.TabulatedSlit`), "ggem" sums it by GGEM every evaluation.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numba
import numpy as np

from ..capsule import Capsule, check_shape
from ..errors import GeometryError
from ..flows import SimpleShear
from ..greens import blake
from ..repulsion import Repulsion
from ..slit import PeriodicSlit
from ..slit import TabulatedSlit
from ..mesh import element_quality, icosphere_level, icosphere_nodes
from ..solver import Progress, Solver
from .base import Scene
from .driver import Output, RunConfig, SceneRun, check_positive

#: the capsule's lowest node may not come closer than this to the wall (units of a)
MIN_WALL_GAP = 0.05
#: a start height must leave at least this gap below the rest sphere
START_MARGIN = 0.1


def _windows(hist, t_now, window):
    """Mean v_c over the last window and the one before it."""
    t = np.array(hist["strain"])
    v = np.array(hist["v"])
    last = v[t > t_now - window + 1e-9]
    prev = v[(t > t_now - 2 * window + 1e-9) & (t <= t_now - window + 1e-9)]
    return last.mean(), prev.mean()


#: how the slit's Green's function is summed for the one capsule: the remainder
#: G_slit − S − I_0 − I_H tabulated about it (:mod:`bie.slit.remainder_table`), or the GGEM sum
SLIT_METHODS = ("table", "ggem")


@dataclasses.dataclass(frozen=True, kw_only=True)
class MigrateConfig(RunConfig):
    """One capsule held at the height ``y0`` above a wall (or in the periodic slit) in shear.

    Parameters
    ----------
    ca : float
        Capillary number Ca = μγ̇r/G on the capsule's own rest radius r (> 0). Required.
    y0 : float
        Centroid height above the wall y = 0, in units of the reference radius a (> r + 0.1,
        and in the slit below H − r − 0.1). Required.
    radius : float
        Rest radius r in units of a (> 0). Default 1.
    shape : path, optional
        Steady unbounded shape to start from (VTU of the shear scene, same nsub and Ca);
        None: a sphere (``transient`` should then cover the shape relaxation). Default None.
    transient : float
        Strain discarded before the first window (≥ 0). Default 2.
    window : float
        Strain over which v_c is averaged (> 0). Default 2.
    tol : float
        The run stops when the means of two consecutive windows agree within this
        relative change. Default 0.01.
    max_strain : float
        Strain limit (≥ transient + 2·window). Default 30.
    every : float
        Strain between output times (v_c is averaged over each). Default 0.1.
    geometry : str
        ``"wall"``: one Blake wall; ``"slit"``: the periodic slit of ``confinement``.
        Default ``"wall"``.
    confinement : float
        2a/H of the slit, in (0, 1) (geometry slit). Default 0.197.
    box : float or None
        Slit period Lx = Lz in units of a (> 2.2); None: 2H. Default None.
    slit_tol : float
        Relative accuracy of the slit's Green's function. Default 1e-4.
    repulsion : bie.repulsion.Repulsion or None
        Short-range repulsion added to the membrane forces. Default None.
    slit_method : str
        One of :data:`SLIT_METHODS`: the slit's smooth remainder tabulated about the
        capsule (``"table"``) or summed by GGEM every evaluation (``"ggem"``). Default
        ``"table"``.
    nsub, bending, dt, dt_factor, scheme, quadrature
        The mesh, membrane and time stepping of :class:`bie.scenes.driver.RunConfig`.
    """

    ca: float
    y0: float
    radius: float = 1.0
    shape: Path | None = None
    transient: float = 2.0
    window: float = 2.0
    tol: float = 0.01
    max_strain: float = 30.0
    every: float = 0.1
    geometry: str = "wall"
    confinement: float = 0.197
    box: float | None = None
    slit_tol: float = 1e-4
    repulsion: Repulsion | None = None
    slit_method: str = "table"

    def __post_init__(self):
        check_positive("Ca", self.ca)
        check_positive("radius", self.radius)
        r = self.radius
        if not np.isfinite(self.y0) or self.y0 <= r + START_MARGIN:
            raise ValueError(f"y0 = {self.y0} overlaps the wall: the capsule (radius {r:g}) needs "
                             f"y0 > {r + START_MARGIN:g}")
        if (self.window <= 0 or self.transient < 0
                or self.max_strain < self.transient + 2 * self.window):
            raise ValueError("need window > 0, transient ≥ 0 and max_strain ≥ transient + 2·window")
        if self.geometry not in ("wall", "slit"):
            raise ValueError(f"geometry must be 'wall' or 'slit', got {self.geometry!r}")
        if self.geometry == "slit":
            if not 0 < self.confinement < 1:
                raise ValueError(f"confinement 2a/H must be in (0, 1), got {self.confinement!r}")
            if self.y0 >= self.height - r - START_MARGIN:
                raise ValueError(f"y0 = {self.y0} overlaps the upper wall of the slit H = "
                                 f"{self.height:.4g}: need y0 < {self.height - r - START_MARGIN:.4g}")
            if not self.period > 2.0 * r + 2 * START_MARGIN:
                raise ValueError(f"slit box {self.period:g} is smaller than the capsule: need > "
                                 f"{2 * r + 2 * START_MARGIN:g}")
            if self.slit_method not in SLIT_METHODS:
                raise ValueError(f"slit method must be one of {', '.join(SLIT_METHODS)}, got "
                                 f"{self.slit_method!r}")
        if self.shape is not None:
            self._set(shape=Path(self.shape))
        super().__post_init__()

    @property
    def height(self) -> float:
        """Height H of the upper wall (inf with one wall)."""
        return 2.0 / self.confinement if self.geometry == "slit" else np.inf

    @property
    def period(self) -> float:
        """The slit's period Lx = Lz (default 2H)."""
        return 2.0 * self.height if self.box is None else float(self.box)

    def scene_run(self, out: Output) -> "MigrateRun":
        return MigrateRun(self, out)


def _geometry(config: MigrateConfig):
    """(Green's function, start centre) of the migrate scene; the slit's α is set by the
    capsule's node density."""
    c = config
    if c.geometry == "wall":
        return blake(0.0), (0.0, c.y0, 0.0)
    box, height = c.period, c.height
    # one capsule has few sources: a long cutoff and a coarse grid are cheapest (measured,
    # nsub 2 in the 2H box: cutoff 5.1 (a quarter period) 23 ms an evaluation, 3a 88 ms);
    # the table then needs the GGEM only to build itself (~1 ms an evaluation)
    # the FFTs on as many threads as the kernels, as in the suspension scene
    kind = TabulatedSlit if c.slit_method == "table" else PeriodicSlit
    green = kind(box, height, box, tol=c.slit_tol,
                 density=icosphere_nodes(c.nsub) / (box * box * height),
                 workers=numba.get_num_threads())
    return green, (box / 2, c.y0, box / 2)


class MigrateRun(SceneRun):
    """The migrate scene in :func:`bie.scenes.driver.run`: v_c at each output time, held
    at y0, until two windows agree."""

    name = "migrate"

    def build(self) -> Solver:
        c = self.config
        green, center = _geometry(c)
        height = c.height
        cap = (Capsule.from_shape(c.shape, c.ca, center, c.bending, c.nsub, c.radius)
               if c.shape is not None else Capsule.sphere(c.nsub, c.ca, center, c.bending, c.radius))
        if cap.x[:, 1].min() < MIN_WALL_GAP or cap.x[:, 1].max() > height - MIN_WALL_GAP:
            raise ValueError(f"y0 = {c.y0}: the starting shape reaches within {MIN_WALL_GAP} of "
                             f"a wall; start farther from it")
        self.cap, self.green = cap, green
        self.scene = Scene([cap], SimpleShear(), green, c.quadrature, repulsion=c.repulsion)
        self.shift = 0.0
        self.hist = {"strain": [], "y": [], "v": [], "D": [], "min_gap": []}
        self.state = {"vm": None, "prev": None, "change": np.inf, "t_out": 0.0, "shift_out": 0.0}
        return c.solver(self.scene, constraints=[self._hold_height])

    def _hold_height(self, xs) -> None:
        (x,) = xs
        dy = self.config.y0 - self.cap.centroid(x)[1]
        x[:, 1] += dy
        self.shift -= dy

    @property
    def until(self) -> float:
        return self.config.max_strain

    @property
    def label(self) -> str:
        return f"migrate Ca={self.config.ca:g} y0={self.config.y0:g}"

    def record(self, s: Solver) -> None:
        c, hist, state = self.config, self.hist, self.state
        (x,) = s.positions()
        gap = float(min(x[:, 1].min(), c.height - x[:, 1].max()))
        if gap < MIN_WALL_GAP:
            raise GeometryError(
                f"step {s.steps} (strain {s.t:.3g}): capsule came within {gap:.3g} of the wall "
                f"(limit {MIN_WALL_GAP}); start higher or use a finer mesh")
        v = (self.shift - state["shift_out"]) / (s.t - state["t_out"])
        state["t_out"], state["shift_out"] = s.t, self.shift
        if not np.isfinite(v):
            raise GeometryError(f"step {s.steps}: non-finite migration velocity")
        hist["strain"].append(s.t)
        hist["y"].append(float(self.cap.centroid(x)[1]))
        hist["v"].append(float(v))
        hist["D"].append(self.cap.taylor(x)[0])
        hist["min_gap"].append(gap)
        if s.t >= c.transient + 2 * c.window - 1e-9:
            state["vm"], state["prev"] = _windows(hist, s.t, c.window)
            state["change"] = abs(state["vm"] - state["prev"]) / max(abs(state["vm"]), 1e-12)

    def stops(self) -> list:
        return [lambda s: "steady" if self.state["change"] <= self.config.tol else None]

    def progress(self, emit, solver: Solver) -> Progress:
        hist, state = self.hist, self.state
        return Progress(emit, self.label, self.until,
                        lambda s: f"y={hist['y'][-1]:.4f} v={hist['v'][-1]:.3e} "
                                  f"window change={state['change']:.2e}")

    def summary(self, solver: Solver, failure=None) -> dict:
        """``y0``, ``y_mean`` (mean height in the window, = y0 to round-off), ``vm``,
        ``vm_spread`` (std of v_c in the window), ``vm_change`` (relative change between the
        last two windows), ``converged``, ``window`` (strain range), the solver's
        statistics, ``wall_s``, ``min_wall_gap``, ``held_shift`` (the total migration
        removed by holding the height), the history and the starting ``shape`` with its Ca."""
        c, cap, green, hist = self.config, self.cap, self.green, self.hist
        t = np.array(hist["strain"])
        sel = t > solver.t - c.window + 1e-9
        vv = np.array(hist["v"])[sel]
        return {
            "scene": "migrate",
            "ca": c.ca,
            "radius": c.radius,
            "nsub": icosphere_level(cap.rest.n_nodes),
            "bending": c.bending,
            "y0": c.y0,
            "geometry": c.geometry,
            **({"H": c.height, "box": [green.lx, c.height, green.lz], "slit": repr(green),
                "slit_method": c.slit_method, "slit_table_builds": getattr(green, "builds", 0)}
               if c.geometry == "slit" else {}),
            "y_mean": float(np.mean(np.array(hist["y"])[sel])),
            "vm": float(vv.mean()),
            "vm_spread": float(vv.std()),
            "vm_change": float(self.state["change"]),
            "converged": bool(self.state["change"] <= c.tol),
            "window": [float(solver.t - c.window), float(solver.t)],
            **solver.stats(),
            "held_shift": float(self.shift),
            "min_wall_gap": float(np.min(hist["min_gap"])),
            "repulsion_events": self.scene.repulsion_events,
            "min_quality": float(element_quality(cap.x, cap.faces).min()),
            "wall_s": self.kept.wall_total(),
            "history": hist,
            "shape": None if c.shape is None else str(c.shape),
            "shape_ca": None if c.shape is None else check_shape(c.shape, cap.rest),
            "commit": self.commit,
        }

    def done(self, summary: dict) -> str:
        return (f"v_m={summary['vm']:.4e} at y={summary['y_mean']:.4f} (strain "
                f"{summary['strain']:.2f}, "
                f"{'converged' if summary['converged'] else 'NOT converged'})")
