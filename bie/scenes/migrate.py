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

``geometry="slit"`` puts the capsule in the periodic slit instead (walls y = 0
at rest and y = H = 2/confinement moving at γ̇H, so u∞ = y x̂ is the same;
box L × H × L, Green's function :class:`bie.slit.green.PeriodicSlit`): the measured
velocity is then v_m(y0) itself, with both walls and their interaction, and no
superposition is needed.  ``slit_method="table"`` (the default) takes the smooth
remainder of that Green's function from a Chebyshev table about the capsule
(:class:`bie.slit.remainder_table.TabulatedSlit`), "ggem" sums it by GGEM every evaluation.
"""
from __future__ import annotations

import time

import numba
import numpy as np

from ..capsule import Capsule
from ..errors import GeometryError
from ..flows import SimpleShear
from ..greens import blake
from ..slit import PeriodicSlit
from ..slit import TabulatedSlit
from ..mesh import element_quality, icosphere_level, icosphere_nodes
from ..quadrature import QuadratureOptions
from ..solver import DT_FACTOR, Progress, Solver, dt_policy
from .base import Scene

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


def _geometry(geometry, y0, confinement, box, slit_tol, nodes, slit_method="table"):
    """(Green's function, start centre, upper wall height) of the migrate scene
    (``nodes``: the capsule's, which set the slit's α through their density)."""
    if geometry == "wall":
        return blake(0.0), (0.0, y0, 0.0), np.inf
    if geometry != "slit":
        raise ValueError(f"geometry must be 'wall' or 'slit', got {geometry!r}")
    if not 0 < confinement < 1:
        raise ValueError(f"confinement 2a/H must be in (0, 1), got {confinement!r}")
    height = 2.0 / confinement
    if y0 >= height - 1.0 - START_MARGIN:
        raise ValueError(f"y0 = {y0} overlaps the upper wall of the slit H = {height:.4g}: "
                         f"need y0 < {height - 1.0 - START_MARGIN:.4g}")
    box = 2.0 * height if box is None else float(box)
    if not box > 2.0 + 2 * START_MARGIN:
        raise ValueError(f"slit box {box:g} is smaller than the capsule: need > {2 + 2 * START_MARGIN:g}")
    if slit_method not in SLIT_METHODS:
        raise ValueError(f"slit method must be one of {', '.join(SLIT_METHODS)}, got {slit_method!r}")
    # one capsule has few sources: a long cutoff and a coarse grid are cheapest (measured,
    # nsub 2 in the 2H box: cutoff 5.1 (a quarter period) 23 ms an evaluation, 3a 88 ms);
    # the table then needs the GGEM only to build itself (~1 ms an evaluation)
    # the FFTs on as many threads as the kernels, as in the suspension scene
    kind = TabulatedSlit if slit_method == "table" else PeriodicSlit
    green = kind(box, height, box, tol=slit_tol, density=nodes / (box * box * height),
                 workers=numba.get_num_threads())
    return green, (box / 2, y0, box / 2), height


def run_migrate(ca: float, y0: float, nsub: int = 2, shape=None, dt: float | None = None,
                dt_factor: float = DT_FACTOR, scheme: str = "rk2",
                quadrature: QuadratureOptions | None = None, transient: float = 2.0,
                window: float = 2.0, tol: float = 0.01, max_strain: float = 30.0,
                every: float = 0.1, progress=None, bending: float = 0.0,
                geometry: str = "wall", confinement: float = 0.197, box: float | None = None,
                slit_tol: float = 1e-4, repulsion=None, slit_method: str = "table") -> dict:
    """Migration velocity of a capsule of capillary number ``ca`` started at height ``y0``.

    ``shape``: steady unbounded shape (VTU from the shear scene); default a
    sphere (then ``transient`` should cover the shape relaxation too).
    Returns ``y0``, ``y_mean`` (mean height in the window, = y0 to round-off), ``vm``,
    ``vm_spread`` (std of v_c in the window), ``vm_change`` (relative change
    between the last two windows), ``converged``, ``window`` (strain range),
    ``strain``, ``steps``, ``dt``, ``wall_s``, ``min_wall_gap``, ``held_shift``
    (the total migration removed by holding the height) and the history.
    """
    if not (np.isfinite(ca) and ca > 0):
        raise ValueError(f"Ca must be > 0, got {ca}")
    if not np.isfinite(y0) or y0 <= 1.0 + START_MARGIN:
        raise ValueError(f"y0 = {y0} overlaps the wall: the capsule (radius 1) needs "
                         f"y0 > {1.0 + START_MARGIN:g}")
    if window <= 0 or transient < 0 or max_strain < transient + 2 * window:
        raise ValueError("need window > 0, transient ≥ 0 and max_strain ≥ transient + 2·window")
    green, center, height = _geometry(geometry, y0, confinement, box, slit_tol,
                                      icosphere_nodes(nsub), slit_method)
    t_start = time.perf_counter()
    cap = (Capsule.from_shape(shape, ca, center, bending, nsub) if shape is not None
           else Capsule.sphere(nsub, ca, center, bending))
    if cap.x[:, 1].min() < MIN_WALL_GAP or cap.x[:, 1].max() > height - MIN_WALL_GAP:
        raise ValueError(f"y0 = {y0}: the starting shape reaches within {MIN_WALL_GAP} of "
                         f"a wall; start farther from it")
    scene = Scene([cap], SimpleShear(), green, quadrature, repulsion=repulsion)
    shift = [0.0]

    def hold_height(xs):
        (x,) = xs
        dy = y0 - cap.centroid(x)[1]
        x[:, 1] += dy
        shift[0] -= dy

    solver = Solver(scene, scheme=scheme, dt_policy=dt_policy(dt, dt_factor),
                    constraints=[hold_height])
    hist = {"strain": [], "y": [], "v": [], "D": [], "min_gap": []}
    state = {"vm": None, "prev": None, "change": np.inf, "t_out": 0.0, "shift_out": 0.0}

    def record(s: Solver):
        (x,) = s.positions()
        gap = float(min(x[:, 1].min(), height - x[:, 1].max()))
        if gap < MIN_WALL_GAP:
            raise GeometryError(
                f"step {s.steps} (strain {s.t:.3g}): capsule came within {gap:.3g} of the wall "
                f"(limit {MIN_WALL_GAP}); start higher or use a finer mesh")
        v = (shift[0] - state["shift_out"]) / (s.t - state["t_out"])
        state["t_out"], state["shift_out"] = s.t, shift[0]
        if not np.isfinite(v):
            raise GeometryError(f"step {s.steps}: non-finite migration velocity")
        hist["strain"].append(s.t)
        hist["y"].append(float(cap.centroid(x)[1]))
        hist["v"].append(float(v))
        hist["D"].append(cap.taylor(x)[0])
        hist["min_gap"].append(gap)
        if s.t >= transient + 2 * window - 1e-9:
            state["vm"], state["prev"] = _windows(hist, s.t, window)
            state["change"] = abs(state["vm"] - state["prev"]) / max(abs(state["vm"]), 1e-12)

    solver.add_task(record, every)
    if progress is not None:
        solver.add_task(Progress(progress, f"migrate Ca={ca:g} y0={y0:g}", max_strain,
                                 lambda s: f"y={hist['y'][-1]:.4f} v={hist['v'][-1]:.3e} "
                                           f"window change={state['change']:.2e}"), every)
    solver.add_stop(lambda s: "steady" if state["change"] <= tol else None)
    solver.evolve(max_strain)
    t = np.array(hist["strain"])
    sel = t > solver.t - window + 1e-9
    vv = np.array(hist["v"])[sel]
    summary = {
        "scene": "migrate",
        "ca": ca,
        "nsub": icosphere_level(cap.rest.n_nodes),
        "bending": bending,
        "y0": y0,
        "geometry": geometry,
        **({"H": height, "box": [green.lx, height, green.lz], "slit": repr(green),
            "slit_method": slit_method, "slit_table_builds": getattr(green, "builds", 0)}
           if geometry == "slit" else {}),
        "y_mean": float(np.mean(np.array(hist["y"])[sel])),
        "vm": float(vv.mean()),
        "vm_spread": float(vv.std()),
        "vm_change": float(state["change"]),
        "converged": bool(state["change"] <= tol),
        "window": [float(solver.t - window), float(solver.t)],
        **solver.stats(),
        "held_shift": float(shift[0]),
        "min_wall_gap": float(np.min(hist["min_gap"])),
        "repulsion_events": scene.repulsion_events,
        "min_quality": float(element_quality(cap.x, cap.faces).min()),
        "wall_s": time.perf_counter() - t_start,
        "history": hist,
    }
    if progress is not None:
        progress(f"migrate Ca={ca:g} y0={y0:g}: done, v_m={summary['vm']:.4e} at "
                 f"y={summary['y_mean']:.4f} (strain {solver.t:.2f}, "
                 f"{'converged' if summary['converged'] else 'NOT converged'})")
    return summary
