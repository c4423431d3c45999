"""Advancing a scene in time: solver state, ``step(dt)``, automatic dt, blow-up checks.

The membrane nodes move with the fluid, dx/dt = u(x) (no-slip membrane), and
are advanced by an explicit scheme of :mod:`bie.schemes`.

*Time step.*  The membrane relaxes on the time μh/G, so the explicit stability
limit scales as dt ∝ Ca·h_min (h_min the smallest edge, time in 1/γ̇).  The
automatic step is ``dt = dt_factor · min_capsules(min(scale · Ca, 1) · h_min)``,
``scale`` the scheme's stability interval relative to Heun's
(:data:`bie.schemes.STEP_SCALE`), re-evaluated every step: where scale·Ca > 1
the advective limit (nodes moving with |u| ~ γ̇a travel at most a fraction of an
edge per step) takes over.  With a
bending modulus E_b the membrane's stiffest modes relax on Ca·h³/E_b, and the
step is further multiplied by min(1, BEND_DT·h²/E_b)
(:meth:`bie.capsule.Capsule.stable_time`).
``DT_FACTOR`` lies below the measured stability limit of every tested Ca and
mesh (``python -m benchmarks bie dt-sweep``, ``tests/bie/test_stability.py``).

*Volume.*  The single layer of a closed surface conserves volume exactly, but
its discretisation does not.  At every stage the normal-velocity correction

    u_n ← u_n + c ∂V/∂x_n,   c = (−Σ_n u_n·∂V/∂x_n + (V0 − V)/dt) / Σ_n |∂V/∂x_n|²

makes the discrete volume rate zero and pulls back any residual drift.  The
removed rate is integrated and reported (``volume_removed``, relative to V0):
it measures the discretisation error, not a physical effect.

*Constraints.*  Optional callables ``constraint(positions)`` applied after
every step, in place (e.g. the migrate scene holds the capsule's height).

*Scenes describe, the solver runs* (the Dedalus pattern): a scene registers
analysis tasks at a cadence of strain (:meth:`Solver.add_task`) and stop
conditions (:meth:`Solver.add_stop`), and :meth:`Solver.evolve` steps, lands on
the task times, runs the tasks and stops.  The time step comes from a policy
object (:class:`FixedDt`, :class:`AutoDt`); a scheme sees only ``rhs(x)``, a
closure of the step (no solver state changes inside it).

*Blow-up.*  After every step the state is checked: non-finite positions,
volume error, a jump of the surface area, inverted (folded) elements and
element quality.  A failed check raises :class:`bie.errors.BlowUp` naming the
cause, the step and what to change.
"""
from __future__ import annotations

import contextlib
import dataclasses
import time

import numpy as np

from margio.runfolder import FOLD_FAILURE

from . import mesh as M
from . import schemes
from .errors import BlowUp

#: default safety factor of the automatic time step, dt = DT_FACTOR · Ca · h_min
DT_FACTOR = 0.5


class Terminated(BaseException):
    """SIGTERM (a batch system's time limit, ``kill``) arrived during a run."""


def _interruption(signum: int) -> BaseException:
    """The exception a signal stands for: Ctrl-C's KeyboardInterrupt or :class:`Terminated`."""
    import signal

    if signum == signal.SIGINT:
        return KeyboardInterrupt()
    return Terminated(f"terminated by signal {signum}; a resume continues from the last "
                      f"checkpoint")


def terminate_raises():
    """Make SIGTERM raise :class:`Terminated`, so that a killed run still saves its state
    and summary (what a resume continues); returns the previous handler for the caller to
    put back, or None where signals cannot be set (not the main thread)."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return None

    def handler(signum, frame):
        raise _interruption(signum)

    return signal.signal(signal.SIGTERM, handler)


@dataclasses.dataclass(frozen=True)
class Checks:
    """Tolerances of the blow-up detection."""

    volume_tol: float = 1e-2        # |V/V0 − 1| after correction
    area_jump: float = 0.05         # |ΔA/A| in one step
    area_max: float = 4.0           # A/A0
    min_quality: float = 0.02       # element shape quality 4√3A/Σl²
    fold: bool = True               # stop at an inverted element (off only to diagnose one)


# ------------------------------------------------------------------ dt policies
class FixedDt:
    """A fixed time step (shortened only to land on analysis and end times)."""

    name = "fixed"

    def __init__(self, dt: float):
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be > 0, got {dt}")
        self.dt = float(dt)

    def __call__(self, solver: "Solver") -> float:
        return self.dt


#: strain over which a stretched step (a scheme with STEP_SCALE > 1) grows from Heun's: a capsule
#: leaving its rest shape deforms fastest in its first strain, where one long step leaves a
#: volume error (measured, ``python -m benchmarks suspension start-volume``: rkc4 at factor 0.75, 24 spheres at
#: φ_v 0.12, 2.2e-3 after the first step; with the ramp 2.7e-4 at most over 5 strain)
START_RAMP = 1.0


class AutoDt:
    """dt = factor · min over capsules of min(scale·Ca, 1)·h_min (Capsule.stable_time).

    ``scale`` is the scheme's real stability interval over Heun's
    (:data:`bie.schemes.STEP_SCALE`: 1 for euler and rk2, 1.26 for rk3, 2.6, 4.9 and 7.8
    for rkc3, rkc4 and rkc5), so a factor is the same fraction of the membrane's relaxation
    limit for every scheme; the advective cap (a node crossing at most ~an edge a step,
    which the shear flow's rotation sets, not a real eigenvalue) is not scaled.  Over the
    first ``ramp`` strain of a run the scale grows linearly from 1 (:data:`START_RAMP`).
    """

    name = "auto"

    def __init__(self, factor: float = DT_FACTOR, ramp: float = START_RAMP):
        if not (np.isfinite(factor) and factor > 0):
            raise ValueError(f"dt_factor must be > 0, got {factor}")
        if not (np.isfinite(ramp) and ramp >= 0):
            raise ValueError(f"dt ramp must be >= 0, got {ramp}")
        self.factor = float(factor)
        self.ramp = float(ramp)

    def __call__(self, solver: "Solver") -> float:
        scale = schemes.STEP_SCALE[solver.scheme_name]
        if solver.t < self.ramp:
            # from Heun's step at strain 0 to the scheme's at ``ramp`` (a resumed run is past it)
            scale = 1.0 + (scale - 1.0) * solver.t / self.ramp
        return self.factor * min(c.stable_time(x, scale)
                                 for c, x in zip(solver.capsules, solver.positions()))


def dt_policy(dt: float | None = None, dt_factor: float = DT_FACTOR):
    """The policy of the CLI options: a fixed ``dt``, or the automatic one with ``dt_factor``."""
    return FixedDt(dt) if dt is not None else AutoDt(dt_factor)


@dataclasses.dataclass
class Task:
    """An analysis task: ``fn(solver)`` every ``every`` strain units (as Dedalus' handlers).

    Steps are shortened to land on the task times.  A task may raise (a
    geometry check) to stop the run with an error.
    """

    fn: object
    every: float
    next: float = 0.0


#: the prefix of a checkpoint's arrays that the scene carries from step to step
HISTORY = "history_"


class Solver:
    """State of a scene advanced in time (Dedalus-like: tasks at a cadence, stop conditions).

    Parameters
    ----------
    scene : bie.scenes.base.Scene
    scheme : name in :data:`bie.schemes.SCHEMES`
    dt_policy : :class:`FixedDt` or :class:`AutoDt` (default: automatic, ``DT_FACTOR``)
    checks : blow-up tolerances
    constraints : callables applied to the positions after every step, in place
    """

    def __init__(self, scene, scheme: str = "rk2", dt_policy=None,
                 checks: Checks | None = None, constraints=()):
        self.scene = scene
        self.scheme_name = scheme
        self.scheme = schemes.get(scheme)
        self.dt_policy = dt_policy or AutoDt()
        self.checks = checks or Checks()
        self.constraints = list(constraints)
        self.capsules = scene.capsules
        self._sizes = [c.x.shape[0] * 3 for c in self.capsules]
        self.state = np.concatenate([c.x.ravel() for c in self.capsules])
        self.t = 0.0
        self.steps = 0
        self.last_dt = None
        self.volume_removed = np.zeros(len(self.capsules))
        # the largest |V/V0 − 1| after any step so far (the end value alone hides a contact)
        self.volume_error_max = np.zeros(len(self.capsules))
        self.wall_s = 0.0
        self.tasks: list[Task] = []
        self._in_step = False           # inside a step of evolve and its tasks
        self._pending: BaseException | None = None
        self.stops = []
        self.stop_reason = None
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
        """Run statistics shared by every scene's summary (JSON-ready).

        ``dt`` is the last step taken.  A fixed dt is shortened to land on the
        analysis times: ``dt_requested`` says what was asked, ``dt_mean`` the mean
        step taken and ``dt_shortened`` whether it was shortened.
        """
        out = {
            "strain": float(self.t),
            "steps": self.steps,
            "dt": float(self.last_dt if self.last_dt is not None else self.dt_policy(self)),
            "dt_policy": self.dt_policy.name,
            "dt_factor": getattr(self.dt_policy, "factor", None),
            "scheme": self.scheme_name,
            "volume_removed": [float(v) for v in self.volume_removed],
            "volume_error_max": [float(v) for v in self.volume_error_max],
            "volume_error": [float(c.volume(x) / c.volume0 - 1.0)
                             for c, x in zip(self.capsules, self.positions())],
        }
        if isinstance(self.dt_policy, FixedDt):
            # steps are shortened to land on analysis and end times: say so, with the mean step
            mean = self.t / self.steps if self.steps else self.dt_policy.dt
            out.update(dt_requested=self.dt_policy.dt, dt_mean=float(mean),
                       dt_shortened=bool(mean < self.dt_policy.dt * (1 - 1e-9)))
        return out

    # ---------------------------------------------------------------- checkpoints
    def save(self, path, meta: dict) -> None:
        """Write the solver state to ``path`` (``.npz``, atomically) with a JSON ``meta`` record.

        The arrays: positions, the removed volume rates, the rest areas, the largest
        volume errors and what the scene carries from step to step (:meth:`Scene.history`,
        prefixed :data:`HISTORY`); the record: strain ``t``, ``steps``, ``last_dt`` and ``wall_s``, then
        the caller's keys (configuration, history, the scene's own counters).
        """
        import json

        from margio.files import atomic_path

        record = {"t": self.t, "steps": self.steps, "last_dt": self.last_dt,
                  "wall_s": self.wall_s, **meta}
        with atomic_path(path, suffix=".npz") as tmp:
            with open(tmp, "wb") as f:
                np.savez(f, state=self.state, volume_removed=self.volume_removed, area=self._area,
                         volume_error_max=self.volume_error_max,
                         **{HISTORY + k: v for k, v in self.scene.history().items()},
                         meta=np.array(json.dumps(record)))

    def restore(self, path) -> dict:
        """Put the state of a checkpoint written by :meth:`save` into this solver (positions,
        volume corrections and the largest volume error so far, rest areas, strain, steps,
        last dt, wall time); returns its meta record.  A temporary that a killed save left
        beside ``path`` is removed.

        The scene must have the run's capsules (count, mesh level, order); its other
        settings (repulsion, bending, quadrature, time step) may differ, which is how a
        diagnosis continues a run with another remedy (``python -m benchmarks suspension fold-remedies``).
        """
        import json

        from margio.files import read_checkpoint, remove_stale_temporaries

        remove_stale_temporaries(path)      # what a save killed before its rename left

        z = read_checkpoint(path)
        meta = json.loads(str(z["meta"]))
        state = z["state"].copy()
        if state.shape != self.state.shape:
            raise ValueError(f"{path}: state of shape {state.shape}, the scene's is "
                             f"{self.state.shape} (other capsules or mesh)")
        self.state = state
        self.volume_removed = z["volume_removed"].copy()
        self._area = z["area"].copy()
        # a checkpoint from before the running maximum was kept: it starts from the state's
        if "volume_error_max" in z:
            self.volume_error_max = z["volume_error_max"].copy()
        else:
            self.volume_error_max = np.abs([c.volume(x) / c.volume0 - 1.0 for c, x in
                                            zip(self.capsules, self.positions())])
        self.t, self.steps = float(meta["t"]), int(meta["steps"])
        self.last_dt, self.wall_s = meta["last_dt"], float(meta["wall_s"])
        self.scene.restore_history({k[len(HISTORY):]: z[k] for k in z if k.startswith(HISTORY)})
        return meta

    # ---------------------------------------------------------------- physics
    def velocity(self, state: np.ndarray, dt: float, removed=None) -> np.ndarray:
        """dx/dt of every node, with the volume correction over a step ``dt``.

        ``removed``: an array to which the volume rate removed from each capsule
        (× dt / V0) is added — the first stage of a step records it.
        """
        xs = self.positions(state)
        us = self.scene.velocities(xs)
        for i, (c, x, u) in enumerate(zip(self.capsules, xs, us)):
            m = M.measures(x, c.faces)
            g = m.volume_gradient
            rate = float(np.einsum("ij,ij->", u, g))
            drift = (c.volume0 - m.volume) / dt
            u += ((drift - rate) / float(np.einsum("ij,ij->", g, g))) * g
            if removed is not None:
                removed[i] += abs(rate) * dt / c.volume0
        return np.concatenate([u.ravel() for u in us])

    def step(self, dt: float | None = None) -> float:
        """Advance by one step (``dt``, or the policy's)."""
        t0 = time.perf_counter()
        dt = dt if dt is not None else self.dt_policy(self)
        self.scene.begin_step(self.t, dt)
        stages = []
        times = schemes.STAGE_TIMES[self.scheme_name]

        def rhs(state):
            # the first stage records the removed volume rate; the step owns this counter
            stages.append(None)
            self.scene.begin_stage(times[len(stages) - 1] * dt)
            return self.velocity(state, dt, self.volume_removed if len(stages) == 1 else None)

        new = self.scheme(rhs, self.state, dt)
        for constraint in self.constraints:
            constraint(self.positions(new))
        self.steps += 1
        self._check(new, dt)
        self.state = new
        self.t += dt
        self.last_dt = dt
        self.wall_s += time.perf_counter() - t0
        return dt

    # --------------------------------------------------------------- evolving
    def add_task(self, fn, every: float) -> None:
        """Run ``fn(solver)`` every ``every`` strain units from now."""
        if not (np.isfinite(every) and every > 0):
            raise ValueError(f"task cadence must be > 0, got {every}")
        self.tasks.append(Task(fn, float(every), self.t + float(every)))

    def add_stop(self, condition) -> None:
        """Stop when ``condition(solver)`` returns a reason (checked after the tasks ran)."""
        self.stops.append(condition)

    def evolve(self, until: float):
        """Step to the strain ``until`` (last step shortened) or the first stop condition.

        Returns the stop reason (``None``: ``until`` reached).
        """
        self.stop_reason = None
        while self.t < until - 1e-12:
            self._in_step = True
            try:
                ran = self._step_and_tasks(until)
            finally:
                self._in_step = False
            if self._pending is not None:
                interruption, self._pending = self._pending, None
                raise interruption
            if ran:
                for cond in self.stops:
                    why = cond(self)
                    if why:
                        self.stop_reason = why
                        break
                if self.stop_reason:
                    break
        self.sync()
        return self.stop_reason

    def _step_and_tasks(self, until: float) -> bool:
        """One step landing on the next task or end time, then the tasks due; whether any ran."""
        dt = self.dt_policy(self)
        for task in self.tasks:
            dt = min(dt, task.next - self.t)
        dt = min(dt, until - self.t)
        self.step(dt)
        ran = False
        for task in self.tasks:
            if self.t >= task.next - 1e-12:
                task.next += task.every
                task.fn(self)
                ran = True
        return ran

    @contextlib.contextmanager
    def whole_steps(self):
        """Within: SIGINT (Ctrl-C) and SIGTERM arriving inside a step of :meth:`evolve` wait
        for the step and its tasks to end, then raise (KeyboardInterrupt, :class:`Terminated`).

        What a caller saves at the interruption is then a state whose time, step count and
        task times belong together (a step half taken, or taken with its tasks not yet due,
        would resume one step off the run never stopped).  Outside a step they raise at
        once.  Where signals cannot be set (not the main thread) this does nothing.
        """
        import signal
        import threading

        if threading.current_thread() is not threading.main_thread():
            yield
            return

        def handler(signum, frame):
            if self._in_step:
                if self._pending is None:
                    self._pending = _interruption(signum)
                return
            raise _interruption(signum)

        previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
        try:
            yield
        finally:
            for sig, h in previous.items():
                signal.signal(sig, h)
            self._pending = None

    # ---------------------------------------------------------------- checks
    def _fail(self, cause: str, dt: float, capsule: int | None = None) -> None:
        raise BlowUp(
            f"step {self.steps} (t = {self.t + dt:.4g}, dt = {dt:.3g}): {cause}; "
            f"reduce the time step ({self._dt_advice()}) "
            f"or refine the mesh", capsule=capsule)

    def _dt_advice(self) -> str:
        if isinstance(self.dt_policy, AutoDt):
            return f"dt_factor is {self.dt_policy.factor:g}, or pass a smaller dt"
        return f"the fixed dt is {self.dt_policy.dt:g}; pass a smaller one or use the automatic dt"

    def _check(self, new: np.ndarray, dt: float) -> None:
        if not np.all(np.isfinite(new)):
            self._fail("non-finite node positions (NaN/inf)", dt)
        ck = self.checks
        for i, (c, x) in enumerate(zip(self.capsules, self.positions(new))):
            m = M.measures(x, c.faces)
            dv = m.volume / c.volume0 - 1.0
            self.volume_error_max[i] = max(self.volume_error_max[i], abs(dv))
            if abs(dv) > ck.volume_tol:
                self._fail(f"capsule {i} volume error {dv:.2e} exceeds "
                           f"{ck.volume_tol:g}", dt, i)
            a = m.area
            if abs(a / self._area[i] - 1.0) > ck.area_jump:
                self._fail(f"capsule {i} area jumped by {a / self._area[i] - 1:+.2%} in one step",
                           dt, i)
            if a / c.area0 > ck.area_max:
                self._fail(f"capsule {i} area grew to {a / c.area0:.2f} × rest area", dt, i)
            self._area[i] = a
            # an element whose area vector opposes its vertices' mean normal is folded
            if ck.fold and m.min_fold <= 0.0:
                self._fail(f"capsule {i} has {FOLD_FAILURE} (a time-step instability, "
                       f"or membrane buckling under compression at high Ca that the mesh "
                       f"cannot resolve)", dt, i)
            q = m.min_quality
            if q < ck.min_quality:
                self._fail(f"capsule {i} element quality fell to {q:.3f} "
                           f"(< {ck.min_quality:g})", dt, i)


class Progress:
    """Analysis task printing a progress line at most every ``interval`` s of wall time.

    ``label: strain t/until <fields(solver)> elapsed …s remaining ~…s``, and always at
    the end time.  ``fraction(solver)``: the share of the run done, for scenes whose end
    is not a strain (default t/until); their line reads ``strain t (limit until)``, since
    ``until`` is then only a bound.  ``start``: the share already done when this
    process began (a resumed run); the remaining time is estimated from this session's pace.
    """

    def __init__(self, emit, label: str, until: float, fields=None, fraction=None,
                 interval: float = 2.0, start: float | None = None):
        self.emit, self.label, self.until = emit, label, float(until)
        self.fields = fields or (lambda s: "")
        # a scene that ends on its own (a separation, a height) has a strain limit, not an end
        self.strain_is_end = fraction is None
        self.fraction = fraction or (lambda s: s.t / self.until if self.until > 0 else 1.0)
        self.interval = interval
        self.t0 = self.last = time.perf_counter()
        # the share done when this process began (a resumed run); None: at the first call
        self.start = start

    def __call__(self, solver: Solver) -> None:
        now = time.perf_counter()
        if self.start is None:
            self.start = min(max(self.fraction(solver), 0.0), 1.0)
        if now - self.last <= self.interval and solver.t < self.until - 1e-9:
            return
        el = now - self.t0
        # the remaining time from this session's pace (a resumed run did the rest earlier)
        done = min(max(self.fraction(solver), 0.0), 1.0)
        frac = max((done - self.start) / max(1.0 - self.start, 1e-12), 1e-3)
        frac = min(frac, 1.0)
        extra = self.fields(solver)
        strain = (f"{solver.t:.2f}/{self.until:g}" if self.strain_is_end
                  else f"{solver.t:.2f} (limit {self.until:g})")
        self.emit(f"{self.label}: strain {strain}{' ' + extra if extra else ''} "
                  f"elapsed {el:.1f}s remaining ~{el * (1 - frac) / frac:.0f}s")
        self.last = now
