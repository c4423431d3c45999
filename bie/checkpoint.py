"""Checkpoints of a long run: the solver state and the scene's record in one ``.npz``.

A run of hours (a fine mesh at small Ca) writes its state every ``every`` strain
units and at the end; a resume continues from there.  A resume refuses a checkpoint
written with another configuration: its trajectory would not be this run's.  Two
schedules:

* :class:`Checkpoint` writes at the first record time past each multiple of ``every``,
  never by a task of its own, so a checkpointed run takes the same steps as one that
  is not, and a resumed run the same steps as one never stopped (the record cadence
  is restored with the state); Ctrl-C or SIGTERM also writes the state of the last
  whole step.  The shear and collide scenes keep their state so.
* :class:`PeriodicCheckpoint` is a task of its own every ``every`` strain (its times
  are step ends) and an interruption keeps the last one written: the suspension's run
  folder, whose series a resume cuts back to the checkpoint.

The arrays and their restore are :meth:`bie.solver.Solver.save` and
:meth:`bie.solver.Solver.restore`; this module keeps the schedule, the
configuration check, the wall time summed over the sessions of a run, and the
save at an interruption.
"""
from __future__ import annotations

import contextlib
import json
import math
import signal
import time
from pathlib import Path

from .solver import Solver, Task, Terminated, terminate_raises


def config_diff(had: dict, asked: dict) -> str:
    """``"key had (asked asked)"`` for every key whose value differs between two configurations."""
    return ", ".join(f"{k} {had.get(k)!r} (asked {asked.get(k)!r})"
                     for k in sorted(set(had) | set(asked)) if had.get(k) != asked.get(k))


def next_multiple(t: float, every: float) -> float:
    """The first multiple of ``every`` after the strain ``t`` (a cadence continued on resume)."""
    return (math.floor(t / every + 1e-9) + 1) * every


class Checkpoint:
    """Where and how often a run keeps its state, and whether it continues one.

    Parameters
    ----------
    path : path-like or None
        The ``.npz`` file; None: the run is not checkpointed (only its wall time is kept).
    every : float
        Strain between checkpoints (> 0).
    config : dict
        JSON-ready settings a resumed run must share with the checkpoint's.
    resume : bool
        Continue from ``path`` (it must exist).
    what : str
        The run's name in error messages ("collision", "shear run").
    flag : str
        The word that begins the resume's error messages ("resume", "--resume").
    defaults : dict, optional
        Settings a checkpoint written before they existed lacks, with the value it then
        had (so that it still resumes).
    """

    def __init__(self, path, every: float, config: dict, resume: bool = False,
                 what: str = "run", flag: str = "resume", defaults: dict | None = None):
        if resume and path is None:
            raise ValueError("resume needs a checkpoint path")
        if resume and not Path(path).is_file():
            raise ValueError(f"{flag}: no checkpoint {path}")
        if not (math.isfinite(every) and every > 0):
            raise ValueError(f"checkpoint_every must be > 0, got {every!r}")
        self.path = None if path is None else Path(path)
        self.every = float(every)
        # through JSON, so that a tuple here equals the list read back
        self.config = json.loads(json.dumps(config))
        self.resume = bool(resume)
        self.what, self.flag = what, flag
        self.defaults = dict(defaults or {})
        self.wall_before = 0.0          # the wall time of the sessions before a resume
        self.record_task: Task | None = None
        self._restored: dict = {}
        self._t0 = time.perf_counter()
        self._next = self.every

    @property
    def enabled(self) -> bool:
        return self.path is not None

    def restore(self, solver: Solver) -> dict:
        """Put the checkpoint's state into ``solver`` where resuming; returns its record
        (the caller's keys of :meth:`save`), or ``{}`` for a fresh run.  The configuration
        is compared before the state is read, so that another run's is named as such."""
        meta = {}
        if self.resume:
            from margio.files import checkpoint_meta

            had = {**self.defaults, **(checkpoint_meta(self.path).get("config") or {})}
            if had != self.config:
                raise ValueError(f"{self.flag}: {self.path} was written by another {self.what}: "
                                 f"{config_diff(had, self.config)}")
            meta = solver.restore(self.path)
            self.wall_before = float(meta.get("wall_total", 0.0))
        self._next = next_multiple(solver.t, self.every)
        self._restored = meta
        return meta

    def attach(self, solver: Solver, task: Task, record) -> None:
        """Ride on the record ``task``: after a record at or past a checkpoint time, save
        with ``record()``.  A resumed run continues the record cadence of the checkpoint."""
        self.record_task = task
        if "next_record" in self._restored:
            task.next = self._restored["next_record"]
        fn = task.fn

        def record_and_save(s: Solver):
            # no task of its own, so the steps a run takes do not depend on whether it is
            # checkpointed
            fn(s)
            if self.due(s):
                self.save(s, record())

        task.fn = record_and_save

    def wall_total(self) -> float:
        """Wall time of the run over all its sessions (s)."""
        return self.wall_before + time.perf_counter() - self._t0

    def save(self, solver: Solver, record: dict) -> None:
        """Write the state with the configuration, the total wall time, ``record`` and
        the next record time."""
        if self.enabled:
            cadence = {} if self.record_task is None else {"next_record": self.record_task.next}
            solver.save(self.path, {"config": self.config, "wall_total": self.wall_total(),
                                    **record, **cadence})

    def due(self, solver: Solver) -> bool:
        """Whether a record at this time should be saved (and, if so, schedule the next)."""
        if not self.enabled or solver.t < self._next - 1e-9:
            return False
        self._next = next_multiple(solver.t, self.every)
        return True

    @contextlib.contextmanager
    def guard(self, solver: Solver, record):
        """Around ``solver.evolve``: Ctrl-C or SIGTERM saves the state of the last whole
        step with ``record()`` before the exception goes on (one arriving inside a step waits
        for the step and its tasks: :meth:`bie.solver.Solver.whole_steps`).  A blow-up is
        not saved: the last periodic checkpoint is what a resume sees."""
        if not self.enabled:
            yield
            return
        with solver.whole_steps():
            try:
                yield
            except (KeyboardInterrupt, Terminated):
                self.save(solver, record())
                raise


class PeriodicCheckpoint(Checkpoint):
    """A checkpoint task of its own every ``every`` strain; an interruption keeps the last.

    The record is the caller's keys then the configuration (no wall time: the run's
    sessions keep their own); see :class:`Checkpoint` for the parameters.
    """

    def attach(self, solver: Solver, task: Task, record) -> None:
        """Save with ``record()`` every ``every`` strain, after the record ``task``."""
        solver.add_task(lambda s: self.save(s, record()), self.every)
        solver.tasks[-1].next = next_multiple(solver.t, self.every)

    def save(self, solver: Solver, record: dict) -> None:
        solver.save(self.path, {**record, "config": self.config})

    @contextlib.contextmanager
    def guard(self, solver: Solver, record):
        """SIGTERM raises (a killed run still writes its summary); nothing is saved."""
        previous = terminate_raises()
        try:
            yield
        finally:
            if previous is not None:
                signal.signal(signal.SIGTERM, previous)
