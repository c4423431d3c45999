"""Explicit time integrators for dx/dt = u(x), a small registry.

* ``euler``: forward Euler, first order;
* ``rk2``: Heun's method (explicit trapezoid), second order;
* ``rk3``: Shu & Osher (1988) strong-stability-preserving RK3.

Each scheme is ``scheme(rhs, x, dt) -> x_new`` on a flat state array.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

Rhs = Callable[[np.ndarray], np.ndarray]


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


SCHEMES = {"euler": euler, "rk2": rk2, "rk3": rk3}
ORDER = {"euler": 1, "rk2": 2, "rk3": 3}


def get(name: str):
    try:
        return SCHEMES[name]
    except KeyError:
        raise ValueError(f"unknown scheme {name!r}; choose from {sorted(SCHEMES)}") from None
