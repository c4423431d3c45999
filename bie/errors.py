"""Errors raised by the solver, each naming cause, step and remedy."""


class BieError(RuntimeError):
    """Base class of the solver's run-time errors."""


class BlowUp(BieError):
    """The explicit time integration became unstable or the mesh degenerated."""


class GeometryError(BieError):
    """An impossible geometry: capsule overlapping a wall or another capsule."""
