"""Kumar & Graham margination model: hydrodynamic Monte Carlo and master equation.

The model (Kumar & Graham 2012, "Mechanism of margination in confined flows of
blood and other multicomponent suspensions") is a monolayer of capsules in the
flow-gradient plane of a slit 0 < y < H, driven by wall-induced migration v_m(y)
and by pair-collision displacements Delta^{alpha beta}(delta). It takes only
tables (see :mod:`hmc.tables`).

Modules
-------
tables           load/validate the six CSV tables, interpolate them as piecewise-linear curves
model            the suspension model from the tables: species present, cases A/B/C, xi mixing
sampler          exact Poisson-process HMC sampler (Koura 1986 null collisions)
master           deterministic finite-volume solution of the same master equation
observables      d-hat, n-hat and their definitions (their estimators: margio.timeseries)
suspension_runs  statistics of direct suspension (B) run folders
calibrate        fit of (n0, xi) to B statistics
synthetic        synthetic tables (tests, benchmarks, examples)
cli              ``python -m hmc run|master|calibrate|bi-stats``
"""

__all__ = ["tables", "model", "sampler", "master", "observables", "suspension_runs",
           "calibrate", "synthetic"]
