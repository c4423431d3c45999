"""Errors raised by the solver, each naming cause, step and remedy."""
from __future__ import annotations


class BieError(RuntimeError):
    """Base class of the solver's run-time errors."""


class BlowUp(BieError):
    """The explicit time integration became unstable or the mesh degenerated; ``capsule``: the
    index of the capsule whose check failed, where one did (a scene may add advice from it)."""

    def __init__(self, message: str, capsule: int | None = None):
        super().__init__(message)
        self.capsule = capsule


class GeometryError(BieError):
    """An impossible geometry: capsule overlapping a wall or another capsule."""
