"""Deterministic solution of the margination master equation (finite volumes).

Kumar & Graham (2012), Eq. (1), for each species alpha:

    dn^a/dt = - d(v^{a,s} n^a)/dy
              + sum_b int [ n^a(y - D) n^b(y - D - delta) - n^a(y) n^b(y - delta) ] |delta| ddelta,

with D = sign(delta) eta Delta^{ab}(|delta|), |delta| <= delta_cut, read as the
jump process that the HMC sampler (:mod:`hmc.sampler`) simulates: a particle of
species a at y meets partners b at y - s at rate |s| n^b(y - s) and jumps to
y + sign(s) eta(y) Delta^{ab}(|s|); the same wall rule (mirror at the
wall-contact planes y = a, H - a; zero migration flux through them).

Discretisation (conservative, second order):

* M cells on [1, H - 1], width h, N_k^a = number per unit x-length in cell k
  (sum_k N_k^a = X_a n0 H);
* migration: central face flux F_{k+1/2} = v(y_{k+1/2}) (N_k + N_{k+1})/(2h),
  zero at the two boundary faces;
* collisions between cells k and l = k - m: with piecewise-constant densities the
  offset s = y - y' is distributed as a hat of half-width h around m h, so the
  pair rate is N_k N_l int |s| 1[|s| <= delta_cut] (1 - |xi|) dxi, s = (m + xi) h,
  integrated by a centroid rule on each half of the hat (split at the cut-off);
  the displaced mass is deposited at the target by linear (cloud-in-cell)
  weights, which conserves number exactly;
* finite N_p (optional, for studies): partners of the same species scaled by
  (N_a - 1)/N_a (mean-field self-exclusion).  The default is the continuum
  equation, the N_p -> infinity limit of the HMC; the HMC differs from it by
  O(1/N_p) (pair correlations), see tests/hmc/test_hmc_agreement.py.

Steady state by pseudo-transient continuation (Kelley & Keyes 1998): linearly
implicit Euler steps (I/dt - J) dN = F(N) with the exact Jacobian J, dt grown by
switched evolution relaxation (dt_{n+1} = dt_n |F_{n-1}|/|F_n|, at least doubled
while the residual falls, halved when it rises), until the
relative residual |F|_1/|N|_1 (per unit strain) is below ``tol``.  Every step
conserves the number of each species exactly (columns of J sum to zero).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from . import _kernels as K
from . import observables as obs
from .tables import Model, wall_factor

DEFAULT_CELLS = 256


class _BlasThreads:
    """Limit OpenBLAS threads during the dense solves (best effort, like threadpoolctl).

    On a busy machine (parallel workflow jobs) multithreaded OpenBLAS spins and a
    256-cell solve went from 0.04 s to 2 s; the solve is small enough for one
    thread.  Finds the loaded OpenBLAS libraries in /proc/self/maps and calls
    their ``*openblas_set_num_threads*``; does nothing where that is impossible.
    """

    _NAMES = ("openblas_set_num_threads", "scipy_openblas_set_num_threads", "scipy_openblas_set_num_threads64_",
              "openblas_set_num_threads64_")

    def __init__(self, n=1):
        self.n = int(n)
        self.calls = []

    _cache = None

    def _libs(self):
        if _BlasThreads._cache is None:
            _BlasThreads._cache = self._find()
        return _BlasThreads._cache

    def _find(self):
        import ctypes

        try:
            paths = {ln.split()[-1] for ln in open("/proc/self/maps") if "openblas" in ln.lower() and "/" in ln}
        except OSError:
            return []
        out = []
        for p in sorted(paths):
            try:
                lib = ctypes.CDLL(p)
            except OSError:
                continue
            for name in self._NAMES:
                if hasattr(lib, name):
                    get = getattr(lib, name.replace("set_", "get_"), None)
                    out.append((getattr(lib, name), get))
                    break
        return out

    def __enter__(self):
        for setf, getf in self._libs():
            old = int(getf()) if getf is not None else None
            setf(self.n)
            self.calls.append((setf, old))
        return self

    def __exit__(self, *exc):
        for setf, old in self.calls:
            if old is not None:
                setf(old)
        return False


def offset_nodes(h, delta_cut):
    """Quadrature nodes (m, s, w) of the cell-pair offset integral.

    For cells k and l = k - m, the rate per N_k N_l is sum of w over the nodes of
    that m; s is the offset y_k - y_l at the node.
    """
    mmax = int(math.ceil(delta_cut / h)) + 1
    ms, ss, ws = [], [], []
    for m in range(-mmax, mmax + 1):
        for a, b in ((-1.0, 0.0), (0.0, 1.0)):
            # restrict the half [a, b] to |s| = |(m + xi) h| <= delta_cut
            lo = max(a, -delta_cut / h - m)
            hi = min(b, delta_cut / h - m)
            if hi <= lo:
                continue
            # weight omega = 1 - |xi| is linear on the half: exact integral and centroid
            om = lambda x: 1.0 - abs(x)  # noqa: E731
            W = 0.5 * (om(lo) + om(hi)) * (hi - lo)
            if W <= 0:
                continue
            # centroid of a trapezoid with heights om(lo), om(hi)
            c = lo + (hi - lo) * (om(lo) + 2 * om(hi)) / (3 * (om(lo) + om(hi)))
            s = (m + c) * h
            if s == 0.0:
                continue
            ms.append(m)
            ss.append(s)
            ws.append(W * abs(s))
    return np.array(ms, dtype=np.int64), np.array(ss), np.array(ws)


@dataclass
class Operator:
    """Precomputed geometry of the discrete operator for one model and grid."""

    M: int
    h: float
    centres: np.ndarray
    faces: np.ndarray
    A: np.ndarray  # migration matrix (ns M x ns M)
    pairs: list  # (a, b, k_idx, l_idx, w, t0, f)


def build_operator(model: Model, cells: int = DEFAULT_CELLS) -> Operator:
    """Migration matrix and collision redistribution arrays on ``cells`` cells."""
    H = model.H
    M = int(cells)
    if M < 8:
        raise ValueError("cells must be >= 8")
    lo, hi = 1.0, H - 1.0
    h = (hi - lo) / M
    faces = np.linspace(lo, hi, M + 1)
    c = 0.5 * (faces[1:] + faces[:-1])
    sp = model.species
    ns = len(sp)
    A = np.zeros((ns * M, ns * M))
    for q, a in enumerate(sp):
        vf = model.velocity[a](faces[1:-1])  # interior faces k+1/2, k = 0..M-2
        o = q * M
        k = np.arange(M - 1)
        # dN_k/dt -= F_{k+1/2}; dN_{k+1}/dt += F_{k+1/2}; F = vf (N_k + N_{k+1}) / (2h)
        A[o + k, o + k] -= vf / (2 * h)
        A[o + k, o + k + 1] -= vf / (2 * h)
        A[o + k + 1, o + k] += vf / (2 * h)
        A[o + k + 1, o + k + 1] += vf / (2 * h)
    m, s, w = offset_nodes(h, model.delta_cut)
    eta = wall_factor(c, H)
    pairs = []
    for qa, a in enumerate(sp):
        for qb, b in enumerate(sp):
            D = model.displacement[a + b](np.abs(s))
            kk = np.repeat(np.arange(M), m.size)
            mm = np.tile(m, M)
            ll = kk - mm
            ok = (ll >= 0) & (ll < M)
            ss = np.tile(s, M)
            yt = c[kk] + np.sign(ss) * eta[kk] * np.tile(D, M)
            # wall rule: mirror at the wall-contact planes
            yt = np.where(yt < lo, 2 * lo - yt, yt)
            yt = np.where(yt > hi, 2 * hi - yt, yt)
            yt = np.clip(yt, lo, hi)
            u = (yt - c[0]) / h
            t0 = np.clip(np.floor(u).astype(np.int64), 0, M - 2)
            f = np.clip(u - t0, 0.0, 1.0)
            pairs.append((qa, qb, kk[ok].copy(), ll[ok].copy(), np.tile(w, M)[ok].copy(), t0[ok].copy(),
                          f[ok].copy()))
    return Operator(M=M, h=h, centres=c, faces=faces, A=A, pairs=pairs)


def _scales(model, n_particles, n0):
    """Self-exclusion factor per ordered pair and species totals."""
    sp = model.species
    frac = model.fractions
    tot = {a: frac[a] * n0 * model.H for a in sp}
    scale = {}
    for a in sp:
        for b in sp:
            sc = 1.0
            if n_particles is not None and a == b:
                na = frac[a] * n_particles
                if na <= 1:
                    raise ValueError(f"species {a} has {na} <= 1 particles")
                sc = (na - 1.0) / na
            scale[a + b] = sc
    return tot, scale


def residual(op: Operator, model: Model, N, scale, with_jacobian=True):
    """F(N) = A N + C(N) and its Jacobian (dense)."""
    ns = len(model.species)
    M = op.M
    F = op.A @ N
    J = op.A.copy() if with_jacobian else np.zeros((1, 1))
    for qa, qb, kk, ll, w, t0, f in op.pairs:
        a, b = model.species[qa], model.species[qb]
        K.collision_assemble(N[qa * M:(qa + 1) * M], N[qb * M:(qb + 1) * M], scale[a + b], kk, ll, w, t0, f,
                             F, J, qa * M, qb * M, with_jacobian)
    assert F.size == ns * M
    return F, J


@dataclass
class MasterResult:
    """Steady state of the master equation.

    ``nhat[sp]`` on cell centres ``y`` (mean 1 over [1, H-1]); ``dhat[sp]``.
    """

    y: np.ndarray
    nhat: dict
    dhat: dict
    N: np.ndarray
    converged: bool
    residual: float
    steps: int
    pseudo_time: float
    wall_time_s: float
    cells: int
    min_density: float
    model: Model
    n0: float
    n_particles: object

    def binned(self, n_bins):
        """n-hat averaged over ``n_bins`` equal bins of [1, H-1] (as the sampler's)."""
        M = self.y.size
        if M % n_bins:
            edges = np.linspace(1.0, self.model.H - 1.0, n_bins + 1)
            out = {}
            for a, v in self.nhat.items():
                cum = np.concatenate([[0.0], np.cumsum(v)]) * (edges[-1] - edges[0]) / M
                xf = np.linspace(edges[0], edges[-1], M + 1)
                ce = np.interp(edges, xf, cum)
                out[a] = np.diff(ce) / np.diff(edges)
            return out
        return {a: v.reshape(n_bins, M // n_bins).mean(axis=1) for a, v in self.nhat.items()}

    def to_dict(self, n_bins=None):
        sp = self.model.species
        d = {
            "model": "master",
            "species": list(sp),
            "xf": self.model.xf, "xi": self.model.xi, "case": self.model.case, "n0": self.n0, "H": self.model.H,
            "delta_cut": self.model.delta_cut,
            "n_particles": self.n_particles,
            "cells": self.cells,
            "dhat": {a: float(self.dhat[a]) for a in sp},
            "dhat_err": {a: 0.0 for a in sp},
            "nhat": {"y": self.y.tolist(), **{a: self.nhat[a].tolist() for a in sp}},
            "converged": bool(self.converged),
            "residual": float(self.residual),
            "steps": int(self.steps),
            "pseudo_time": float(self.pseudo_time),
            "min_density": float(self.min_density),
            "wall_time_s": float(self.wall_time_s),
        }
        if n_bins:
            b = self.binned(n_bins)
            d["nhat_binned"] = {"y": obs.bin_centres(self.model.H, n_bins).tolist(), **{a: b[a].tolist() for a in sp}}
        return d


def solve(model: Model, n0: float, cells: int = DEFAULT_CELLS, n_particles=None, tol: float = 1e-11,
          max_steps: int = 400, dt0: float = 20.0, N_init=None, blas_threads: int = 1) -> MasterResult:
    """March the discrete master equation to its steady state.

    Parameters
    ----------
    model : hmc.tables.Model
    n0 : float
        Mean area number density (a^-2).
    cells : int
        Finite-volume cells on [1, H - 1].
    n_particles : int or None
        None (default): the continuum (N_p -> infinity) equation, the limit the
        HMC converges to.  An integer scales same-species partners by
        (N_a - 1)/N_a (mean-field self-exclusion); this does NOT reproduce the
        O(1/N_p) bias of a finite-N_p HMC run (which also comes from pair
        correlations), so it is kept for studies only.
    tol : float
        Converged when |F|_1/|N|_1 < tol (per unit strain).
    max_steps : int
    dt0 : float
        First pseudo-time step (strain).
    blas_threads : int
        OpenBLAS threads for the dense solves (1: fastest on a shared machine).

    Raises
    ------
    RuntimeError if not converged in ``max_steps``; FloatingPointError on NaN.
    """
    if not (n0 > 0 and math.isfinite(n0)):
        raise ValueError(f"n0 must be > 0, got {n0}")
    if n_particles is not None and (int(n_particles) != n_particles or n_particles < 2):
        raise ValueError(f"N_p must be an integer >= 2, got {n_particles}")
    t_start = time.perf_counter()
    op = build_operator(model, cells)
    tot, scale = _scales(model, n_particles, n0)
    sp = model.species
    M = op.M
    if N_init is None:
        N = np.concatenate([np.full(M, tot[a] / M) for a in sp])
    else:
        N = np.asarray(N_init, float).copy()
    norm = N.sum()
    F, J = residual(op, model, N, scale)
    res = np.abs(F).sum() / norm
    dt, t_pseudo, steps = dt0, 0.0, 0
    eye = np.eye(N.size)
    while res >= tol:
        if steps >= max_steps:
            raise RuntimeError(f"master equation not converged after {steps} steps (residual {res:.3g})")
        with _BlasThreads(blas_threads):
            dN = sla.solve(eye / dt - J, F, check_finite=True)
        N = N + dN
        t_pseudo += dt
        steps += 1
        F, J = residual(op, model, N, scale)
        if not np.all(np.isfinite(F)):
            raise FloatingPointError("master equation produced non-finite values")
        new = np.abs(F).sum() / norm
        # SER with a floor on the growth: grow dt at least x2 while the residual
        # falls, cut it when it rises (plain SER creeps when the residual falls slowly)
        ratio = res / max(new, 1e-300)
        dt = min(dt * (min(max(ratio, 2.0), 10.0) if ratio > 1.0 else 0.5), 1e12)
        res = new
    # cell average of |y - H/2| for piecewise-constant density (exact also for the
    # cell that straddles the centreline when M is odd)
    fa, fb, mid = op.faces[:-1] - model.H / 2, op.faces[1:] - model.H / 2, op.centres - model.H / 2
    dist = np.where(fa * fb < 0, (fa**2 + fb**2) / (2 * op.h), np.abs(mid))
    nhat, dhat = {}, {}
    for q, a in enumerate(sp):
        Na = N[q * M:(q + 1) * M]
        nhat[a] = Na / Na.sum() * M  # mean 1 over [1, H-1]
        dhat[a] = float(2.0 * (Na * dist).sum() / (Na.sum() * model.H))
    return MasterResult(y=op.centres, nhat=nhat, dhat=dhat, N=N, converged=True, residual=float(res), steps=steps,
                        pseudo_time=t_pseudo, wall_time_s=time.perf_counter() - t_start, cells=M,
                        min_density=float(N.min() / N.max()), model=model, n0=float(n0), n_particles=n_particles)


def grid_convergence(model: Model, n0: float, cells=(64, 128, 256), n_particles=None):
    """d-hat on successively refined grids and the observed order of convergence.

    Returns dict with ``cells``, ``dhat`` (per species lists) and ``order``
    (per species, from the last three grids: log2(|d1 - d2| / |d2 - d3|)).
    """
    res = [solve(model, n0, c, n_particles) for c in cells]
    out = {"cells": list(cells), "dhat": {}, "order": {}}
    for a in model.species:
        d = [r.dhat[a] for r in res]
        out["dhat"][a] = d
        if len(d) >= 3:
            e1, e2 = abs(d[-3] - d[-2]), abs(d[-2] - d[-1])
            out["order"][a] = float(np.log2(e1 / e2)) if e2 > 0 else float("inf")
    return out


def extrapolated(model: Model, n0: float, cells: int = DEFAULT_CELLS, n_bins: int = 40, n_particles=None):
    """Richardson extrapolation of d-hat and binned n-hat from ``cells``/2 and ``cells``.

    The scheme is second order (see :func:`grid_convergence`), so
    f = (4 f_h - f_2h)/3; ``*_grid_err`` = |f - f_h| estimates the grid error
    left in the single-grid result.  ``cells`` must be even.
    """
    if cells % 2:
        raise ValueError("cells must be even")
    fine = solve(model, n0, cells, n_particles)
    coarse = solve(model, n0, cells // 2, n_particles)
    bf, bc = fine.binned(n_bins), coarse.binned(n_bins)
    out = {"cells": [cells // 2, cells], "dhat": {}, "dhat_grid_err": {}, "nhat": {}, "nhat_grid_err": {},
           "y": obs.bin_centres(model.H, n_bins)}
    for a in model.species:
        d = (4 * fine.dhat[a] - coarse.dhat[a]) / 3
        out["dhat"][a] = d
        out["dhat_grid_err"][a] = abs(d - fine.dhat[a])
        n = (4 * bf[a] - bc[a]) / 3
        out["nhat"][a] = n
        out["nhat_grid_err"][a] = np.abs(n - bf[a])
    out["fine"] = fine
    return out
