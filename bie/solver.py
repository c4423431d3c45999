"""Advancing a scene in time: solver state, ``step(dt)``, automatic dt, blow-up checks.

The membrane nodes move with the fluid, dx/dt = u(x) (no-slip membrane), and
are advanced by an explicit scheme of :mod:`bie.schemes`.

*Time step.*  The membrane relaxes on the time μh/G, so the explicit stability
limit scales as dt ∝ Ca·h_min (h_min the smallest edge, time in 1/γ̇).  The
automatic step is ``dt = dt_factor · min_capsules(min(Ca, 1) · h_min)``,
re-evaluated every step: for Ca > 1 the advective limit (nodes moving with
|u| ~ γ̇a travel at most a fraction of an edge per step) takes over.  With a
bending modulus E_b the membrane's stiffest modes relax on Ca·h³/E_b, and the
step is further multiplied by min(1, BEND_DT·h²/E_b)
(:meth:`bie.capsule.Capsule.stable_time`).
``DT_FACTOR`` lies below the measured stability limit of every tested Ca and
mesh (``benchmarks/dt_sweep.py``, ``tests/bie/test_stability.py``).

*Volume.*  The single layer of a closed surface conserves volume exactly, but
its discretisation does not.  At every stage the normal-velocity correction

    u_n ← u_n + c ∂V/∂x_n,   c = (−Σ_n u_n·∂V/∂x_n + (V0 − V)/dt) / Σ_n |∂V/∂x_n|²

makes the discrete volume rate zero and pulls back any residual drift.  The
removed rate is integrated and reported (``volume_removed``, relative to V0):
it measures the discretisation error, not a physical effect.

*Constraints.*  Optional callables ``constraint(positions)`` applied after
every step, in place (e.g. the migrate scene holds the capsule's height).

*Blow-up.*  After every step the state is checked: non-finite positions,
volume error, a jump of the surface area, inverted (folded) elements and
element quality.  A failed check raises :class:`bie.errors.BlowUp` naming the
cause, the step and what to change.
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np

from . import mesh as M
from . import schemes
from .errors import BlowUp

#: default safety factor of the automatic time step, dt = DT_FACTOR · Ca · h_min
DT_FACTOR = 0.5


@dataclasses.dataclass(frozen=True)
class Checks:
    """Tolerances of the blow-up detection."""

    volume_tol: float = 1e-2        # |V/V0 − 1| after correction
    area_jump: float = 0.05         # |ΔA/A| in one step
    area_max: float = 4.0           # A/A0
    min_quality: float = 0.02       # element shape quality 4√3A/Σl²


class Solver:
    """State of a scene advanced in time.

    Parameters
    ----------
    scene : bie.scenes.base.Scene
    scheme : name in :data:`bie.schemes.SCHEMES`
    dt : fixed time step, or None for the automatic one
    dt_factor : safety factor of the automatic step
    """

    def __init__(self, scene, scheme: str = "rk2", dt: float | None = None,
                 dt_factor: float = DT_FACTOR, checks: Checks | None = None,
                 constraints=()):
        self.scene = scene
        self.scheme_name = scheme
        self.scheme = schemes.get(scheme)
        if dt is not None and not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be > 0, got {dt}")
        if not (np.isfinite(dt_factor) and dt_factor > 0):
            raise ValueError(f"dt_factor must be > 0, got {dt_factor}")
        self.fixed_dt = dt
        self.dt_factor = float(dt_factor)
        self.checks = checks or Checks()
        self.constraints = list(constraints)
        self.capsules = scene.capsules
        self._sizes = [c.x.shape[0] * 3 for c in self.capsules]
        self.state = np.concatenate([c.x.ravel() for c in self.capsules])
        self.t = 0.0
        self.steps = 0
        self.volume_removed = np.zeros(len(self.capsules))
        self.wall_s = 0.0
        self._dt = None
        self._first_stage = True
        self._area = np.array([c.area() for c in self.capsules])

    # ----------------------------------------------------------- state access
    def positions(self, state=None) -> list[np.ndarray]:
        state = self.state if state is None else state
        out, k = [], 0
        for n in self._sizes:
            out.append(state[k:k + n].reshape(-1, 3))
            k += n
        return out

    def sync(self) -> None:
        """Copy the solver state into the capsules' positions."""
        for c, x in zip(self.capsules, self.positions()):
            c.x = x.copy()

    def stats(self) -> dict:
        """Run statistics shared by every scene's summary (JSON-ready)."""
        return {
            "strain": float(self.t),
            "steps": self.steps,
            "dt": float(self.fixed_dt or self.auto_dt()),
            "dt_factor": self.dt_factor,
            "scheme": self.scheme_name,
            "volume_removed": [float(v) for v in self.volume_removed],
            "volume_error": [float(c.volume(x) / c.volume0 - 1.0)
                             for c, x in zip(self.capsules, self.positions())],
        }

    def auto_dt(self) -> float:
        return self.dt_factor * min(c.stable_time(x)
                                    for c, x in zip(self.capsules, self.positions()))

    # ---------------------------------------------------------------- physics
    def rhs(self, state: np.ndarray) -> np.ndarray:
        xs = self.positions(state)
        us = self.scene.velocities(xs)
        for i, (c, x, u) in enumerate(zip(self.capsules, xs, us)):
            g = M.volume_gradient(x, c.faces)
            rate = float(np.einsum("ij,ij->", u, g))
            drift = (c.volume0 - M.volume(x, c.faces)) / self._dt
            u += ((drift - rate) / float(np.einsum("ij,ij->", g, g))) * g
            if self._first_stage:
                self.volume_removed[i] += abs(rate) * self._dt / c.volume0
        self._first_stage = False
        return np.concatenate([u.ravel() for u in us])

    def step(self, dt: float | None = None) -> float:
        """Advance by one step (``dt``, the fixed one, or the automatic one)."""
        t0 = time.perf_counter()
        dt = dt if dt is not None else (self.fixed_dt or self.auto_dt())
        self._dt = dt
        self._first_stage = True
        new = self.scheme(self.rhs, self.state, dt)
        for constraint in self.constraints:
            constraint(self.positions(new))
        self.steps += 1
        self._check(new, dt)
        self.state = new
        self.t += dt
        self.wall_s += time.perf_counter() - t0
        return dt

    def run_until(self, t_end: float, callback=None, every: float | None = None):
        """Step until ``t_end`` (last step shortened); ``callback(self)`` every ``every``."""
        next_out = self.t + every if every else None
        while self.t < t_end - 1e-12:
            dt = self.fixed_dt or self.auto_dt()
            if next_out is not None:
                dt = min(dt, next_out - self.t)
            dt = min(dt, t_end - self.t)
            self.step(dt)
            if next_out is not None and self.t >= next_out - 1e-12:
                next_out += every
                if callback is not None and callback(self) is False:
                    break
        self.sync()

    # ---------------------------------------------------------------- checks
    def _fail(self, cause: str, dt: float) -> None:
        raise BlowUp(
            f"step {self.steps} (t = {self.t + dt:.4g}, dt = {dt:.3g}): {cause}; "
            f"reduce the time step (dt_factor is {self.dt_factor:g}, or pass a smaller dt) "
            f"or refine the mesh")

    def _check(self, new: np.ndarray, dt: float) -> None:
        if not np.all(np.isfinite(new)):
            self._fail("non-finite node positions (NaN/inf)", dt)
        ck = self.checks
        for i, (c, x) in enumerate(zip(self.capsules, self.positions(new))):
            v = M.volume(x, c.faces)
            if abs(v / c.volume0 - 1.0) > ck.volume_tol:
                self._fail(f"capsule {i} volume error {v / c.volume0 - 1:.2e} exceeds "
                           f"{ck.volume_tol:g}", dt)
            a = M.area(x, c.faces)
            if abs(a / self._area[i] - 1.0) > ck.area_jump:
                self._fail(f"capsule {i} area jumped by {a / self._area[i] - 1:+.2%} in one step",
                           dt)
            if a / c.area0 > ck.area_max:
                self._fail(f"capsule {i} area grew to {a / c.area0:.2f} × rest area", dt)
            self._area[i] = a
            av = M.area_vectors(x, c.faces)
            nn = M.node_normals(x, c.faces)
            nbar = nn[c.faces].sum(axis=1)
            if np.any(np.einsum("ij,ij->i", av, nbar) <= 0.0):
                self._fail(f"capsule {i} has inverted (folded) elements (a time-step instability, "
                       f"or membrane buckling under compression at high Ca that the mesh "
                       f"cannot resolve)", dt)
            q = M.element_quality(x, c.faces).min()
            if q < ck.min_quality:
                self._fail(f"capsule {i} element quality fell to {q:.3f} "
                           f"(< {ck.min_quality:g})", dt)
