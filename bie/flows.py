"""Background (undisturbed) flows u∞(x).

Simple shear with rate γ̇ (= 1 in the package units), flow x, gradient y:

    u∞ = γ̇ (y − y0) x̂.

With y0 = 0 and a wall at y = 0 it satisfies no slip on the wall, so it is
also the undisturbed flow of the wall-bounded scenes (Blake kernel).
"""
from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class SimpleShear:
    """u∞ = rate (y − y0) x̂."""

    rate: float = 1.0
    y0: float = 0.0

    def velocity(self, x: np.ndarray) -> np.ndarray:
        u = np.zeros_like(x)
        u[:, 0] = self.rate * (x[:, 1] - self.y0)
        return u
