"""Explicit time integrators for dx/dt = u(x), a small registry.

* ``euler``: forward Euler, first order;
* ``rk2``: Heun's method (explicit trapezoid), second order;
* ``rk3``: Shu & Osher (1988) strong-stability-preserving RK3;
* ``rkc3``, ``rkc4``, ``rkc5``: the damped second-order Runge–Kutta–Chebyshev methods of
  s = 3, 4, 5 stages (van der Houwen & Sommeijer 1980; Sommeijer, Shampine & Verwer 1997;
  Verwer 1996 for the damping).

Each scheme is ``scheme(rhs, x, dt) -> x_new`` on a flat state array.

*Why RKC.*  The membrane's stiff modes relax: the Jacobian of the node velocity
(a symmetric mobility times the Hessian of the membrane energy) has eigenvalues close
to the negative real axis, and they bound an explicit step (docs/design.md, section 3.6).
An s-stage RKC method is built on the Chebyshev polynomial T_s, whose stability interval
[−β_s, 0] grows as s²:

    w0 = 1 + ε/s²,  w1 = T_s'(w0)/T_s''(w0),  ε = 2/13 (the damping),
    b_j = T_j''(w0)/T_j'(w0)² (j ≥ 2),  b_0 = b_1 = b_2,  a_j = 1 − b_j T_j(w0),
    Y_0 = x,  Y_1 = Y_0 + μ̃_1 dt F(Y_0),  μ̃_1 = b_1 w1,
    Y_j = (1 − μ_j − ν_j) Y_0 + μ_j Y_{j−1} + ν_j Y_{j−2} + μ̃_j dt F(Y_{j−1}) + γ̃_j dt F(Y_0),
    μ_j = 2 w0 b_j/b_{j−1},  ν_j = −b_j/b_{j−2},  μ̃_j = 2 w1 b_j/b_{j−1},  γ̃_j = −a_{j−1} μ̃_j,
    x_new = Y_s,

with the stability polynomial P_s(z) = a_s + b_s T_s(w0 + w1 z) and β_s = (1 + w0)/w1
≈ (2/3)(s² − 1)(1 − 2ε/15) (s evaluations of F a step).  Per evaluation that is
β_s/s ≈ 1.7, 2.4, 3.1 for s = 3, 4, 5 against 1 for Heun (interval [−2, 0], two
evaluations).

:data:`STABILITY` is each scheme's real stability interval; the automatic time step
(:class:`bie.solver.AutoDt`) stretches the membrane's relaxation limit by its ratio to
Heun's (:data:`STEP_SCALE`), not the advective cap.  Measured (docs/design.md, section 3.6):
in a φ_v 0.12 suspension rk2's longer steps break the volume bound before its stability
limit, and rkc4 at dt factor 0.75 makes 520 strain/h against rk2's 292–316 at 1.0 and 462
at 1.5 (2 threads), with a collision Δ within 1.2e-3 of the converged one (rk2 at 1.5:
2.8e-4) and 20× less volume drift.
"""
from __future__ import annotations

import functools
from typing import Callable

import numpy as np

Rhs = Callable[[np.ndarray], np.ndarray]

#: damping of the RKC polynomials (Sommeijer, Shampine & Verwer 1997)
RKC_DAMPING = 2.0 / 13.0


def euler(rhs: Rhs, x: np.ndarray, dt: float) -> np.ndarray:
    return x + dt * rhs(x)


def rk2(rhs: Rhs, x: np.ndarray, dt: float) -> np.ndarray:
    k1 = rhs(x)
    k2 = rhs(x + dt * k1)
    return x + 0.5 * dt * (k1 + k2)


def rk3(rhs: Rhs, x: np.ndarray, dt: float) -> np.ndarray:
    x1 = x + dt * rhs(x)
    x2 = 0.75 * x + 0.25 * (x1 + dt * rhs(x1))
    return x / 3.0 + 2.0 / 3.0 * (x2 + dt * rhs(x2))


@functools.lru_cache(maxsize=None)
def rkc_coefficients(s: int, damping: float = RKC_DAMPING) -> dict:
    """The coefficients of the s-stage second-order RKC method (module docstring).

    Returns a dict of ``w0``, ``w1``, ``beta`` (the stability interval (1 + w0)/w1) and the
    per-stage arrays ``a``, ``b``, ``mu``, ``nu``, ``mut``, ``gt`` (index j = 0..s; entries
    that the recurrence does not use are 0).
    """
    if not (isinstance(s, int) and s >= 2):
        raise ValueError(f"RKC needs s >= 2 stages, got {s!r}")
    w0 = 1.0 + damping / s ** 2
    t = np.zeros(s + 1)       # T_j(w0), T_j'(w0), T_j''(w0) by the three-term recurrence
    t1 = np.zeros(s + 1)
    t2 = np.zeros(s + 1)
    t[0], t[1], t1[1] = 1.0, w0, 1.0
    for j in range(2, s + 1):
        t[j] = 2 * w0 * t[j - 1] - t[j - 2]
        t1[j] = 2 * t[j - 1] + 2 * w0 * t1[j - 1] - t1[j - 2]
        t2[j] = 4 * t1[j - 1] + 2 * w0 * t2[j - 1] - t2[j - 2]
    w1 = t1[s] / t2[s]
    b = np.zeros(s + 1)
    b[2:] = t2[2:] / t1[2:] ** 2
    b[0] = b[1] = b[2]
    a = 1.0 - b * t
    mu, nu, mut, gt = (np.zeros(s + 1) for _ in range(4))
    mut[1] = b[1] * w1
    for j in range(2, s + 1):
        mu[j] = 2 * w0 * b[j] / b[j - 1]
        nu[j] = -b[j] / b[j - 2]
        mut[j] = 2 * w1 * b[j] / b[j - 1]
        gt[j] = -a[j - 1] * mut[j]
    return {"w0": w0, "w1": w1, "beta": (1.0 + w0) / w1, "a": a, "b": b, "mu": mu, "nu": nu,
            "mut": mut, "gt": gt}


def rkc_amplification(s: int, z):
    """P_s(z) = a_s + b_s T_s(w0 + w1 z): the factor of one step on dx/dt = λx, z = λ dt."""
    c = rkc_coefficients(s)
    return c["a"][s] + c["b"][s] * np.polynomial.chebyshev.chebval(
        c["w0"] + c["w1"] * np.asarray(z), [0.0] * s + [1.0])


def rkc(s: int):
    """The s-stage second-order RKC scheme ``scheme(rhs, x, dt)``."""
    c = rkc_coefficients(s)
    mu, nu, mut, gt = c["mu"], c["nu"], c["mut"], c["gt"]

    def scheme(rhs: Rhs, x: np.ndarray, dt: float) -> np.ndarray:
        f0 = rhs(x)
        prev, cur = x, x + mut[1] * dt * f0
        for j in range(2, s + 1):
            new = ((1.0 - mu[j] - nu[j]) * x + mu[j] * cur + nu[j] * prev
                   + mut[j] * dt * rhs(cur) + gt[j] * dt * f0)
            prev, cur = cur, new
        return cur

    scheme.__name__ = scheme.__qualname__ = f"rkc{s}"
    scheme.__doc__ = f"Second-order Runge–Kutta–Chebyshev, {s} stages (module docstring)."
    return scheme


SCHEMES = {"euler": euler, "rk2": rk2, "rk3": rk3,
           "rkc3": rkc(3), "rkc4": rkc(4), "rkc5": rkc(5)}
ORDER = {"euler": 1, "rk2": 2, "rk3": 3, "rkc3": 2, "rkc4": 2, "rkc5": 2}
#: evaluations of the right-hand side a step
STAGES = {"euler": 1, "rk2": 2, "rk3": 3, "rkc3": 3, "rkc4": 4, "rkc5": 5}
#: real stability interval [−β, 0] of each scheme's amplification factor
STABILITY = {"euler": 2.0, "rk2": 2.0, "rk3": 2.5127453266183286,
             **{f"rkc{s}": rkc_coefficients(s)["beta"] for s in (3, 4, 5)}}
#: the automatic dt relative to Heun's: the ratio of the stability intervals
STEP_SCALE = {k: v / STABILITY["rk2"] for k, v in STABILITY.items()}


def stage_times(name: str) -> tuple:
    """The times, in fractions of the step, at which scheme ``name`` evaluates the right-hand
    side, in the order it does (the abscissae c_j): read off the stages' states on dx/dt = 1
    from x = 0 over a unit step, where each stage's state is its time."""
    times = []

    def clock(x):
        times.append(float(x[0]))
        return np.ones(1)

    get(name)(clock, np.zeros(1), 1.0)
    return tuple(times)


def get(name: str):
    try:
        return SCHEMES[name]
    except KeyError:
        raise ValueError(f"unknown scheme {name!r}; choose from {sorted(SCHEMES)}") from None


#: the stage times c_j of each scheme (:func:`stage_times`)
STAGE_TIMES = {name: stage_times(name) for name in SCHEMES}
