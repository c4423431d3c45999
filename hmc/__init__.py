"""Kumar & Graham margination model: hydrodynamic Monte Carlo and master equation.

The model (Kumar & Graham 2012, "Mechanism of margination in confined flows of
blood and other multicomponent suspensions") is a monolayer of capsules in the
flow-gradient plane of a slit 0 < y < H, driven by wall-induced migration v_m(y)
and by pair-collision displacements Delta^{alpha beta}(delta). It takes only
tables (see :mod:`hmc.tables`).

Modules
-------
tables       load/validate the six CSV tables, interpolation, xi mixing, cases A/B/C
sampler      exact Poisson-process HMC sampler (Koura 1986 null collisions)
observables  n-hat histograms, d-hat, burn-in (MSER), batch means, replicas
master       deterministic finite-volume solution of the same master equation
cli          ``python -m hmc run|master``
"""

__all__ = ["tables", "sampler", "observables", "master"]
