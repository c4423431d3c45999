"""Checkpoints of a long run: the solver state and the scene's record in one ``.npz``.

A run of hours (a fine mesh at small Ca) writes its state every ``every`` strain
units, at Ctrl-C or SIGTERM and at the end; a resume continues from there.  The
checkpoint is written at the first record time past each multiple of ``every``,
never by a task of its own, so a checkpointed run takes the same steps as one that
is not, and a resumed run the same steps as one never stopped (the record cadence
is restored with the state).  A resume refuses a checkpoint written with another
configuration: its trajectory would not be this run's.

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

from .solver import Solver, Terminated, terminate_raises


def config_diff(had: dict, asked: dict) -> str:
    """``"key had (asked asked)"`` for every key whose value differs between two configurations."""
    return ", ".join(f"{k} {had.get(k)!r} (asked {asked.get(k)!r})"
                     for k in sorted(set(had) | set(asked)) if had.get(k) != asked.get(k))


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
    """

    def __init__(self, path, every: float, config: dict, resume: bool = False,
                 what: str = "run"):
        if resume and path is None:
            raise ValueError("resume needs a checkpoint path")
        if resume and not Path(path).is_file():
            raise ValueError(f"resume: no checkpoint {path}")
        if not (math.isfinite(every) and every > 0):
            raise ValueError(f"checkpoint_every must be > 0, got {every!r}")
        self.path = None if path is None else Path(path)
        self.every = float(every)
        # through JSON, so that a tuple here equals the list read back
        self.config = json.loads(json.dumps(config))
        self.resume = bool(resume)
        self.what = what
        self.wall_before = 0.0          # the wall time of the sessions before a resume
        self._t0 = time.perf_counter()
        self._next = self.every

    @property
    def enabled(self) -> bool:
        return self.path is not None

    def restore(self, solver: Solver) -> dict:
        """Put the checkpoint's state into ``solver`` where resuming; returns its record
        (the caller's keys of :meth:`save`), or ``{}`` for a fresh run."""
        meta = {}
        if self.resume:
            meta = solver.restore(self.path)
            if meta.get("config") != self.config:
                raise ValueError(f"resume: {self.path} was written by another {self.what}: "
                                 f"{config_diff(meta.get('config') or {}, self.config)}")
            self.wall_before = float(meta["wall_total"])
        self._next = self._after(solver.t)
        return meta

    def wall_total(self) -> float:
        """Wall time of the run over all its sessions (s)."""
        return self.wall_before + time.perf_counter() - self._t0

    def save(self, solver: Solver, record: dict) -> None:
        """Write the state with the configuration, the total wall time and ``record``."""
        if self.enabled:
            solver.save(self.path, {"config": self.config, "wall_total": self.wall_total(),
                                    **record})

    def due(self, solver: Solver) -> bool:
        """Whether a record at this time should be saved (and, if so, schedule the next)."""
        if not self.enabled or solver.t < self._next - 1e-9:
            return False
        self._next = self._after(solver.t)
        return True

    def _after(self, t: float) -> float:
        return (math.floor(t / self.every + 1e-9) + 1) * self.every

    @contextlib.contextmanager
    def guard(self, solver: Solver, record):
        """Around ``solver.evolve``: SIGTERM raises, and Ctrl-C or SIGTERM saves the state
        of the last whole step with ``record()`` before the exception goes on.  A blow-up
        is not saved: the last periodic checkpoint is what a resume sees."""
        previous = terminate_raises() if self.enabled else None
        try:
            yield
        except (KeyboardInterrupt, Terminated):
            self.save(solver, record())
            raise
        finally:
            if previous is not None:
                signal.signal(signal.SIGTERM, previous)
