"""The one driver of every scene: :func:`run` (validation, checkpoint/resume, progress, summary).

A run is given three things, kept apart:

* *what is simulated*: a scene's configuration, a frozen dataclass derived from
  :class:`RunConfig` (:class:`bie.scenes.shear.ShearConfig`,
  :class:`bie.scenes.migrate.MigrateConfig`, :class:`bie.scenes.collide.CollideConfig`,
  :class:`bie.scenes.suspension.SuspensionConfig`).  It holds every setting that decides
  the numbers a run computes, checks them when it is made, and says which of them a
  resumed run must share with its checkpoint;
* *where it writes*: an :class:`Output` (summary, checkpoint, the scene's own files,
  progress lines, whether to continue a stopped run), none of which changes the numbers;
* *how it is advanced*: :class:`bie.solver.Solver` with the time-step policy and the
  integration scheme of :mod:`bie.schemes` that the configuration names.

Each configuration makes its :class:`SceneRun`, the small per-scene part: it builds the
scene and its solver, records what the scene measures at each output time, names its stop
conditions and writes its summary.  :func:`run` does the rest, the same for every scene:
refuses outputs the scene does not write, continues a checkpoint (the configuration checked
first, the record cadence restored), runs the scene's tasks, the checkpoint schedule and the
progress line at the record cadence, stops a resumed run whose checkpoint already met a stop
condition without a step, saves the state at the end, and writes the scene's files and its
summary (a summary that cannot be written takes those files with it).
"""
from __future__ import annotations

import dataclasses
import numbers
from pathlib import Path
from typing import Callable

from ..checkpoint import Checkpoint, next_multiple
from ..mesh import NSUB_RANGE
from ..quadrature import QuadratureOptions
from ..schemes import SCHEMES
from ..solver import DT_FACTOR, Progress, Solver, dt_policy


def radius_record(*radii: float) -> dict:
    """A checkpoint's record of capsule radii: nothing where every radius is the reference
    1, so that checkpoints of unit capsules keep their configuration."""
    if all(r == 1.0 for r in radii):
        return {}
    return {"radius": radii[0]} if len(radii) == 1 else {"radii": list(radii)}


def check_positive(name: str, value, strict: bool = True) -> None:
    """Refuse a value that is not a finite number > 0 (or ≥ 0), naming it."""
    try:
        ok = float(value) < float("inf") and (float(value) > 0 if strict else float(value) >= 0)
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ValueError(f"{name} must be {'>' if strict else '≥'} 0, got {value}")


@dataclasses.dataclass(frozen=True, kw_only=True)
class RunConfig:
    """The settings every scene shares: the capsules' mesh and membrane, and how it is advanced.

    Parameters
    ----------
    nsub : int
        Icosphere level of every capsule's mesh (1..5; level 2 has 162 nodes). Default 2.
    bending : float
        Reduced bending modulus E_b = κ_B/(G a²) of the membranes (dimensionless, ≥ 0;
        :mod:`bie.bending`). Default 0.
    dt : float or None
        Fixed time step in units of 1/γ̇, shortened only to land on output times; None: the
        automatic step of :class:`bie.solver.AutoDt`. Default None.
    dt_factor : float
        Safety factor of the automatic step (> 0; :data:`bie.solver.DT_FACTOR`, 0.5).
    scheme : str
        Time integrator, a name in :data:`bie.schemes.SCHEMES`. Default ``"rk2"``.
    quadrature : bie.quadrature.QuadratureOptions
        Orders and thresholds of the single-layer quadrature. Default (or None)
        ``QuadratureOptions()``.
    """

    nsub: int = 2
    bending: float = 0.0
    dt: float | None = None
    dt_factor: float = DT_FACTOR
    scheme: str = "rk2"
    quadrature: QuadratureOptions = QuadratureOptions()

    def __post_init__(self):
        lo, hi = NSUB_RANGE
        if not (isinstance(self.nsub, numbers.Integral) and not isinstance(self.nsub, bool)
                and lo <= self.nsub <= hi):
            raise ValueError(f"nsub must be an integer in {lo}..{hi}, got {self.nsub!r}")
        self._set(nsub=int(self.nsub))
        check_positive("bending", self.bending, strict=False)
        if self.dt is not None:
            check_positive("dt", self.dt)
        check_positive("dt_factor", self.dt_factor)
        if self.scheme not in SCHEMES:
            raise ValueError(f"unknown scheme {self.scheme!r}; choose from {sorted(SCHEMES)}")
        if self.quadrature is None:
            self._set(quadrature=QuadratureOptions())
        if not isinstance(self.quadrature, QuadratureOptions):
            raise ValueError(f"quadrature must be QuadratureOptions, got {self.quadrature!r}")

    def _set(self, **values) -> None:
        """Normalise fields of the frozen instance (sequences to tuples, paths to Path)."""
        for name, value in values.items():
            object.__setattr__(self, name, value)

    def solver(self, scene, constraints=()) -> Solver:
        """The solver that advances ``scene`` with this configuration's step and scheme."""
        return Solver(scene, scheme=self.scheme, dt_policy=dt_policy(self.dt, self.dt_factor),
                      constraints=constraints)

    def stepping(self) -> dict:
        """The time step and scheme as a checkpoint's configuration keeps them."""
        return {"dt": self.dt, "dt_factor": self.dt_factor, "scheme": self.scheme}

    def checkpoint_config(self) -> dict:
        """The JSON-ready settings a resumed run must share with its checkpoint."""
        raise NotImplementedError

    @classmethod
    def _decoded(cls, record: dict) -> dict:
        """The fields of a checkpoint's configuration record, from JSON back to their types."""
        if "quadrature" in record:
            record["quadrature"] = QuadratureOptions(**record["quadrature"])
        return record

    @classmethod
    def from_checkpoint(cls, record: dict, /, **fields):
        """The configuration a checkpoint's ``config`` record was written by.

        ``fields``: the settings the record does not keep (the end strain, cadences, and
        for the suspension the time step a resumed run may change) and any to override;
        the rest take their defaults.
        """
        names = {f.name for f in dataclasses.fields(cls)}
        kept = cls._decoded({k: v for k, v in record.items() if k in names})
        return cls(**{**kept, **fields})

    def scene_run(self, out: "Output") -> "SceneRun":
        """The per-scene part of :func:`run` for this configuration."""
        raise NotImplementedError


@dataclasses.dataclass(frozen=True)
class Output:
    """Where a run writes, and whether it continues a stopped run (nothing here changes
    what it computes).

    Parameters
    ----------
    summary : path, optional
        The summary JSON, written atomically at the end. Default None: not written.
    checkpoint : path, optional
        The ``.npz`` state the run keeps (:mod:`bie.checkpoint`). Default None: none.
    resume : bool
        Continue the run of ``checkpoint`` (of ``folder``). Default False.
    progress : callable, optional
        ``progress(line)`` receives the progress lines. Default None: none.
    shape : path, optional
        The steady shape (VTU with the rest positions), of the ``shear`` scene.
    snapshots : path, optional
        A ParaView series (``.pvd``) of the surfaces, of the ``collide`` scene.
    folder : path, optional
        The run folder of the ``suspension`` scene (:mod:`margio.runfolder`: series,
        checkpoint, summary, snapshots), in place of ``summary`` and ``checkpoint``.
    """

    summary: Path | None = None
    checkpoint: Path | None = None
    resume: bool = False
    progress: Callable[[str], None] | None = None
    shape: Path | None = None
    snapshots: Path | None = None
    folder: Path | None = None

    #: the fields that name files
    FILES = ("summary", "checkpoint", "shape", "snapshots", "folder")

    def __post_init__(self):
        for name in self.FILES:
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, Path(value))


class SceneRun:
    """The per-scene part of :func:`run`; a scene overrides what it needs.

    Parameters
    ----------
    config : RunConfig
        The scene's configuration.
    out : Output
        Where it writes.
    """

    #: the scene's name (in messages)
    name = "scene"
    #: the run's name in the checkpoint's messages
    what = "run"
    #: the fields of :class:`Output` the scene writes
    writes = frozenset({"summary"})
    #: whether a failed run still writes its summary (saying how far it got and why)
    summary_at_failure = False

    def __init__(self, config: RunConfig, out: Output):
        self.config, self.out = config, out
        self.commit = None          # the code's commit as the run starts, set by run()
        self.kept: Checkpoint | None = None     # how the state is kept, set by run()

    # ------------------------------------------------------------ before the run
    def check(self) -> None:
        """Refuse outputs the scene does not write (a scene adds its own rules)."""
        for name in Output.FILES:
            if getattr(self.out, name) is not None and name not in self.writes:
                raise ValueError(f"the {self.name} scene writes no {name}: leave it out")

    def checkpoint(self) -> Checkpoint:
        """How the run keeps its state: at ``out.checkpoint`` every ``checkpoint_every`` of
        the configuration, riding on the record, where the scene writes one; else not at
        all (only its wall time)."""
        if "checkpoint" not in self.writes:
            return Checkpoint(None, 1.0, {}, self.out.resume, what=self.what)
        c = self.config
        return Checkpoint(self.out.checkpoint, c.checkpoint_every, c.checkpoint_config(),
                          self.out.resume, what=self.what)

    def build(self) -> Solver:
        """The scene and the solver that advances it, at the start."""
        raise NotImplementedError

    def begin(self, solver: Solver, meta: dict) -> None:
        """Before the first step: take the scene's record back from a checkpoint's ``meta``
        (``{}`` for a fresh run)."""

    # ------------------------------------------------------------- during the run
    @property
    def every(self) -> float:
        """Strain between output times."""
        return self.config.every

    @property
    def until(self) -> float:
        """The strain the run ends at (or its limit, for a scene that stops on its own)."""
        raise NotImplementedError

    def tasks(self) -> list:
        """(fn, every) of tasks to run before the record at their times (default none)."""
        return []

    def start(self, solver: Solver) -> None:
        """What a fresh run records at strain 0 (default nothing)."""

    def record(self, solver: Solver) -> None:
        """What the scene measures at an output time."""

    def stops(self) -> list:
        """Stop conditions ``condition(solver) -> reason or None`` (default none)."""
        return []

    def saved(self, solver: Solver) -> dict:
        """The scene's record a checkpoint keeps beside the solver state."""
        return {}

    def progress(self, emit, solver: Solver) -> Progress:
        """The progress task of the run."""
        return Progress(emit, self.label, self.until)

    @property
    def label(self) -> str:
        """The run's name in its progress lines."""
        return self.name

    # -------------------------------------------------------------- after the run
    def failed(self, solver: Solver, error: BaseException) -> BaseException:
        """The error a failure raises (default ``error``; a scene may add advice)."""
        return error

    def close(self, solver: Solver) -> None:
        """Release what the run holds open (also after a failure)."""

    def summary(self, solver: Solver, failure: BaseException | None = None) -> dict:
        """The JSON-ready summary; ``failure``: the error that ended a failed run (only
        where :attr:`summary_at_failure`)."""
        raise NotImplementedError

    @property
    def summary_path(self) -> Path | None:
        return self.out.summary

    def done(self, summary: dict) -> str | None:
        """The last progress line, after ``label: done, `` (default none)."""
        return None

    def finish(self, solver: Solver) -> list:
        """Write the scene's own files at the end; returns them (removed again where the
        summary cannot be written)."""
        return []


def _stopped(solver: Solver):
    """The first stop condition ``solver`` meets now (a checkpoint of a finished run)."""
    return next((why for why in (cond(solver) for cond in solver.stops) if why), None)


def _write_summary(path, summary: dict) -> None:
    from margio.files import write_json

    write_json(path, summary)


def run(config: RunConfig, out: Output | None = None) -> dict:
    """Run (or, with ``out.resume``, continue) the scene of ``config``; returns its summary.

    Parameters
    ----------
    config : RunConfig
        A scene's configuration (checked when it was made).
    out : Output, optional
        Where the run writes (default: nowhere; the summary is only returned).

    Returns
    -------
    dict
        The scene's JSON-ready summary (the keys of each scene's ``summary``), also written
        to the summary file where ``out`` names one.

    Raises
    ------
    ValueError
        Outputs the scene does not write, a resume without its checkpoint or of another
        configuration, and the scene's own refusals.
    bie.errors.BieError
        A failed run (a blow-up, an impossible geometry); the checkpoint written before
        it is kept.
    """
    from margio.files import source_commit

    out = Output() if out is None else out
    job = config.scene_run(out)
    job.check()
    job.commit = source_commit()        # the code as it starts (a run may outlast an edit)
    ck = job.kept = job.checkpoint()
    solver = job.build()
    meta = ck.restore(solver)
    job.begin(solver, meta)
    # tasks continue the cadence of an interrupted run
    for fn, every in job.tasks():
        solver.add_task(fn, every)
        solver.tasks[-1].next = next_multiple(solver.t, every)
    solver.add_task(job.record, job.every)
    record = solver.tasks[-1]
    record.next = next_multiple(solver.t, job.every)
    ck.attach(solver, record, lambda: job.saved(solver))
    if out.progress is not None:
        solver.add_task(job.progress(out.progress, solver), job.every)
        # on the record's times: progress lines do not change the steps taken
        solver.tasks[-1].next = record.next
    for condition in job.stops():
        solver.add_stop(condition)
    failure = None
    try:
        with ck.guard(solver, lambda: job.saved(solver)):
            if not meta:
                job.start(solver)
            solver.stop_reason = _stopped(solver) if meta else None
            if solver.stop_reason is None:
                solver.evolve(job.until)
            solver.sync()
            ck.save(solver, job.saved(solver))
    except BaseException as e:
        failure = job.failed(solver, e)
        if failure is e:
            raise
        raise failure from e
    finally:
        job.close(solver)
        if failure is not None and job.summary_at_failure:
            _write_summary(job.summary_path, job.summary(solver, failure))
    summary = job.summary(solver)
    line = job.done(summary)
    if line is not None and out.progress is not None:
        out.progress(f"{job.label}: done, {line}")
    files = job.finish(solver)
    if job.summary_path is not None:
        try:
            _write_summary(job.summary_path, summary)
        except BaseException:
            for path in files:          # the scene's files and its summary, or neither
                Path(path).unlink(missing_ok=True)
            raise
    return summary
