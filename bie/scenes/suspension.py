"""Scene ``suspension`` (first part): the box, the species counts and the start of a
capsule suspension in the periodic slit — the paper's "B" simulations.

Bookkeeping.  N capsules of rest radius a = 1 between walls y = 0 and y = H =
2/confinement, periodic in x and z with Lx = Lz = L; the volume fraction

    φ_v = N (4π/3) a³ / (L H L)    ⇒    L = √(N (4π/3) / (φ_v H)).

Species.  A floppy fraction X_f gives N_f = X_f·N floppy capsules and N − N_f
stiff ones; X_f·N must be a whole number (to 1e-9): a fractional count is
refused with the nearest N that works, never rounded silently.

Start.  Centres drawn uniformly (seeded, reproducible) in the accessible region
1 + gap ≤ y ≤ H − 1 − gap and anywhere in x and z, a draw kept only if it is at
least 2 + gap from every kept centre (minimum image in x and z); rest spheres,
species assigned at random among the capsules.  A box too full to place N
capsules so is refused (one line, with the φ_v reached).

The time integration, outputs, checkpoints and statistics of the run are the
next part (issue 13); :func:`suspension_scene` returns the scene that
:class:`bie.solver.Solver` advances.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..capsule import Capsule
from ..flows import SimpleShear
from ..slit import PeriodicSlit
from .base import Scene

#: capsule volume (a = 1)
VOLUME = 4.0 * math.pi / 3.0


@dataclasses.dataclass(frozen=True)
class SuspensionBox:
    """The periodic slit box of N capsules at volume fraction φ_v."""

    n: int
    phi: float
    confinement: float
    height: float
    length: float           # Lx = Lz

    @property
    def volume_fraction(self) -> float:
        """φ_v recomputed from the box (equals ``phi`` to round-off)."""
        return self.n * VOLUME / (self.length * self.height * self.length)


def suspension_box(n: int, phi: float, confinement: float) -> SuspensionBox:
    """Box of ``n`` capsules at volume fraction ``phi`` in the slit of 2a/H = ``confinement``."""
    if not (isinstance(n, (int, np.integer)) and n >= 1):
        raise ValueError(f"the suspension needs N ≥ 1 capsules, got {n!r}")
    if not (np.isfinite(phi) and 0 < phi < 0.5):
        raise ValueError(f"volume fraction φ_v must be in (0, 0.5), got {phi!r}")
    if not (np.isfinite(confinement) and 0 < confinement < 1):
        raise ValueError(f"confinement 2a/H must be in (0, 1), got {confinement!r}")
    height = 2.0 / confinement
    length = math.sqrt(n * VOLUME / (phi * height))
    if length <= 2.0:
        raise ValueError(f"N = {n} at φ_v = {phi:g} gives a box L = {length:.3g} smaller than "
                         f"a capsule (2a): use more capsules or a lower φ_v")
    return SuspensionBox(int(n), float(phi), float(confinement), height, length)


def species_counts(n: int, xf: float) -> tuple[int, int]:
    """(stiff, floppy) numbers for a floppy fraction ``xf``; X_f·N must be whole."""
    if not (np.isfinite(xf) and 0 <= xf <= 1):
        raise ValueError(f"X_f must be in [0, 1], got {xf!r}")
    nf = xf * n
    if abs(nf - round(nf)) > 1e-9:
        ok = [m for m in range(max(1, n - 8), n + 9) if abs(xf * m - round(xf * m)) <= 1e-9]
        hint = f"; N = {', '.join(map(str, ok))} would work" if ok else ""
        raise ValueError(f"X_f = {xf:g} of N = {n} capsules is {nf:g} floppy ones, not a whole "
                         f"number (counts are not rounded){hint}")
    return n - int(round(nf)), int(round(nf))


def place_centres(box: SuspensionBox, seed: int, gap: float = 0.1,
                  max_draws: int = 200_000) -> np.ndarray:
    """Random non-overlapping centres (N, 3), uniform in the accessible region (see module)."""
    if gap < 0:
        raise ValueError(f"placement gap must be ≥ 0, got {gap!r}")
    lo, hi = 1.0 + gap, box.height - 1.0 - gap
    if hi < lo:
        raise ValueError(f"slit H = {box.height:.4g} leaves no room for a capsule with gap {gap:g}")
    rng = np.random.default_rng(seed)
    kept = np.empty((box.n, 3))
    k = 0
    dmin2 = (2.0 + gap) ** 2
    L = box.length
    for _ in range(max_draws):
        c = rng.uniform([0.0, lo, 0.0], [L, hi, L])
        if k:
            d = kept[:k] - c
            d[:, 0] -= L * np.round(d[:, 0] / L)
            d[:, 2] -= L * np.round(d[:, 2] / L)
            if np.min(np.einsum("ij,ij->i", d, d)) < dmin2:
                continue
        kept[k] = c
        k += 1
        if k == box.n:
            return kept
    reached = k * VOLUME / (L * box.height * L)
    raise ValueError(f"φ_v = {box.phi:g} is too large to place N = {box.n} capsules at random "
                     f"(placed {k}, φ_v {reached:.3g}, after {max_draws} draws): lower φ_v or "
                     f"the gap")


def suspension_scene(cas: tuple[float, float], xf: float, phi: float, n: int,
                     confinement: float = 0.197, nsub: int = 2, seed: int = 1,
                     gap: float = 0.1, bending: float = 0.0, slit_tol: float = 1e-4,
                     quadrature=None):
    """The suspension at its start: (scene, box, species) with species 0 stiff, 1 floppy.

    ``cas`` = (Ca_s, Ca_f).  Walls y = 0 at rest and y = H moving at γ̇H, so the
    undisturbed flow is u∞ = y x̂ (:class:`bie.flows.SimpleShear`).
    """
    box = suspension_box(n, phi, confinement)
    ns, nf = species_counts(n, xf)
    centres = place_centres(box, seed, gap)
    species = np.array([0] * ns + [1] * nf)
    np.random.default_rng(seed + 1).shuffle(species)
    caps = [Capsule.sphere(nsub, cas[s], tuple(c), bending) for s, c in zip(species, centres)]
    green = PeriodicSlit(box.length, box.height, box.length, tol=slit_tol)
    return Scene(caps, SimpleShear(), green, quadrature), box, species
