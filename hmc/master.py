"""Deterministic solution of the margination master equation (finite volumes).

Kumar & Graham (2012), Eq. (1), for each species alpha:

    dn^a/dt = - d(v^{a,s} n^a)/dy
              + sum_b int [ n^a(y - D) n^b(y - D - delta) - n^a(y) n^b(y - delta) ] |delta| ddelta,

with D = sign(delta) eta Delta^{ab}(|delta|), |delta| <= delta_cut, read as the
jump process that the HMC sampler (:mod:`hmc.sampler`) simulates: a particle of
species a at y meets partners b at y - s at rate |s| n^b(y - s) and jumps to
y + sign(s) eta(y) Delta^{ab}(|s|); the same wall rule (mirror at the
wall-contact planes y = a, H - a; zero migration flux through them).

Discretisation (conservative):

* M cells on [1, H - 1], width h, N_k^a = number per unit x-length in cell k
  (sum_k N_k^a = X_a n0 H); a species of another radius r has its own M cells on its
  accessible region [r, H - r], width h_a = (H - 2r)/M;
* migration flux through the interior face k+1/2, G = v(y_{k+1/2}) N_face / h,
  zero at the two boundary faces.  ``flux="positive"`` (default): upwind
  reconstruction, N_face = N_k + s_k/2 for v > 0 and N_{k+1} - s_{k+1}/2 for
  v < 0, from Fromm's (1968) centred slope c_k = (N_{k+1} - N_{k-1})/2
  (one-sided in the two end cells) smoothly clipped to |s| <= 2 N_k:
  s_k = 2 c_k N_k / sqrt(4 N_k^2 + c_k^2 + eps^2) (:func:`positive_slope`), with a
  density floor eps = 1e-8 of the species' mean cell number (``DENSITY_FLOOR``): in
  the cells the migration empties, where N and c are round-off of either sign, the
  flux is first-order upwind and its Jacobian stable, instead of a ratio of round-off
  numbers whose eigenvalues may have Re > 0.  Both face
  values of a cell lie in [0, 2 N_k], so the outflow of an empty cell is zero
  and the semi-discrete equation keeps n >= 0 (the collision loss is
  proportional to N_k and the gains are >= 0).  Where the density is resolved
  (|c| << N) s = c (1 - c^2/(8 N^2) + ...): second order.  The clip is smooth
  (not a TVD limiter, which clips smooth extrema to first order and whose
  kinks make the Jacobian one-sided at symmetric states; a C^1 van Albada
  variant tried moved the unstable eigenvalue of the dense case below to
  1.7e-6 at 1024 cells, against 3.1e-7 with this flux and 3.2e-7 central).
  ``flux="central"``: the former central flux N_face = (N_k + N_{k+1})/2,
  second order but oscillating where the cell Peclet number is large (min n =
  -1.05e-2 of the peak on the dense synthetic tables at 256 cells, -1e-4 at
  512);
* collisions between cells k and l = k - m: with piecewise-constant densities the
  offset s = y - y' is distributed as a hat of half-width h around m h, so the
  pair rate is N_k N_l int |s| 1[|s| <= delta_cut] (1 - |xi|) dxi, s = (m + xi) h,
  integrated by a centroid rule on each half of the hat (split at the cut-off).
  Between species of unequal radii (grids of widths h_a, h_b) the offset of the two
  cells' points is distributed as the convolution of the two boxes, a trapezoid of
  half-width (h_a + h_b)/2 with a flat top of half-width |h_a - h_b|/2, around the
  centres' offset: the same centroid rule on each linear piece, split at s = 0 and at
  the cut-off (:func:`pair_offset_nodes`), which is exact for the rate (|s| is linear on
  each piece).  The rate carries the pair's cross-section factor sigma_ab
  (:mod:`hmc.model`);
  the displaced mass is deposited at the target by linear (cloud-in-cell)
  weights, which conserves number exactly and keeps it non-negative;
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

Stability of the steady state (linear, about the discrete root N*): the
eigenvalues of J = dF/dN.  The number of each species is conserved
(1_a^T J = 0), so J has one zero eigenvalue per species (the directions that
change a species' total) and maps into the zero-sum subspace S.  The analysis
uses J restricted to S, in the basis e_k - e_{last(a)} of S:
R_ij = J_ij - J_{i, last(a_j)} with the last cell of each species removed
(rows and columns), whose eigenvalues are those of J without the mass zeros.
The eigenvalues of R nearest 0 come from ARPACK in shift-invert mode about
sigma = 0 (``scipy.sparse.linalg.eigs``; Lehoucq, Sorensen & Yang 1998), one LU
of R, not a dense eigensolve.  Re lambda > 0: the state is unstable (its
e-folding strain is 1/lambda); the slowest stable mode sets the relaxation
strain tau = 1/|Re lambda| of the deterministic equation.  For a linearised
Markov process the fluctuations about the mean regress with the same
eigenvalues (linear-noise approximation, van Kampen 2007, ch. X), so an HMC
series has tau_int <= 2 tau (an exponential with rate 1/tau integrates to 2 tau),
and a run needs >= 5 tau of burn-in plus 40 tau_int of window (the sampler's
``error_reliable`` rule): ``advised_strain`` = 85 tau per replica.

Symmetry breaking: the solve starts from the uniform (symmetric) state and the
model is symmetric about H/2, so it can only reach a symmetric root.  When that
root is unstable, the solver perturbs it along the unstable eigenvector (real
part, amplitude 1e-3 of the largest N; sign: the suspension's centroid moves
to +y, the mirror image is the equally stable twin) and marches in pseudo time
with dt <= 0.5/lambda_max (implicit Euler amplifies the unstable mode by 2 per
step, instead of jumping back to the root as Newton would) until the residual
has fallen 1e3 below its peak, then lets dt grow; the state it reaches is
analysed again and returned, with the symmetric one reported beside it.

A claimed instability changes what is returned only when the dynamics confirm it
(:func:`confirm_instability`): the state perturbed along the mode and the state itself
are advanced by four implicit Euler steps of dt = 1/(2 lambda) in time, each solved by
Newton on F to round-off, and the perturbation must grow at no less than half the
claimed rate.  An unconfirmed eigenvalue is reported (``unconfirmed_max_eig``, with
the check) beside a state returned as stable; a march that ends on a state whose
instability is confirmed too has no stable steady state to return (``NotConverged``).

Grid error (:func:`grid_error`): the same solve on M/2 cells, started from the
fine solution summed over pairs of cells (so it lands on the same branch where
the coarse grid has it; ``same_branch`` says whether it did), Richardson for a
second-order scheme: err = |d_M - d_{M/2}| / 3.

Cost at 512 cells (2-core machine, one thread; ``python -m benchmarks hmc master-stability``):
the eigen-analysis takes 0.04-0.08 s beside a 0.5-0.8 s solve (smooth and
phi_v = 0.04 tables) and the grid error 0.1-0.2 s, so both are on by default;
the dense case's march to the stable state, after the check of its mode by the dynamics
(2.4 s), makes its solve 6 s.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
from margio.threads import one_blas_thread

from . import _kernels as K
from . import observables as obs
from ._kernels import wall_factor
from .tables import A_RADIUS, accessible
from .model import Model

#: default grid: the fast preset's (512 cells: d̂ grid error ≲ 2e-4 on smooth tables, 1e-4 on the
#: symmetry-broken dense state, below the HMC errors it is compared with; 256 cells were 0.011 off
#: for the dense floppy species); ~1 s a solve
DEFAULT_CELLS = 512
FLUXES = ("positive", "central")
DEFAULT_FLUX = "positive"
#: the positive flux's density floor eps over a species' mean cell number (:func:`positive_slope`):
#: far above the round-off left in an emptied cell (seen: 5e-14 of the peak), far below any
#: resolved density (the flux moves by O(eps^2 / N^2) there)
DENSITY_FLOOR = 1e-8
#: eigenvalues with Re below this (per strain) count as zero (e-folding strain > 1e10)
ZERO_EIG = 1e-10
#: advised HMC strain per replica in units of the slowest relaxation strain (see module docstring)
STRAIN_PER_TAU = 85.0
#: a state with asymmetry() above this is symmetry-broken (a symmetric solve stays near rounding:
#: 6e-7 for the unstable symmetric root of the dense case at 512 cells, whose mode amplifies it;
#: the broken state there: 1.7)
ASYMMETRIC = 1e-3


class NotConverged(RuntimeError):
    """The pseudo-time march did not reach the residual tolerance (a failed run, not bad input).

    ``exit_code`` = 1 is what ``python -m hmc master`` returns for it (2 is bad input).
    """

    exit_code = 1


def slit_factor(H, radius=A_RADIUS):
    """H / (H - 2r): n-hat's mean over the accessible region [r, H - r] (r = a by default).

    The paper normalises n-hat_a = n_a / n0^a with n0^a = X_a n0 the species'
    mean density over the whole slit 0 < y < H, while all centres lie in
    [a, H - a].  Defined here (not taken from :mod:`hmc.observables`) so the
    master equation does not depend on that module's normalisation.
    """
    lo, hi = accessible(H, radius)
    return H / (hi - lo)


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


def pair_offset_nodes(ca, ha, cb, hb, cut):
    """Quadrature nodes (k, l, s, w) of the offset integral between two grids of cell widths
    ``ha``, ``hb`` and centres ``ca``, ``cb``.

    For cell k of the first grid and cell l of the second, the offset s = y - y' of two
    points uniform in them is d + u, d = ca[k] - cb[l], u of trapezoidal density (the
    convolution of the two boxes); the rate per N_k N_l is int |s| 1[|s| <= cut] p(u) du,
    the sum of w over the nodes of (k, l).  The density is split into its three linear
    pieces and each at s = 0 and s = +-cut; on each sub-piece the centroid rule is exact
    for the rate, and s is the offset at the centroid.
    """
    hi_w, lo_w = max(ha, hb), min(ha, hb)
    p, q = 0.5 * (ha + hb), 0.5 * (hi_w - lo_w)
    # pairs of cells whose offsets reach |s| <= cut
    l0 = np.searchsorted(cb, ca - cut - p, side="left")
    l1 = np.searchsorted(cb, ca + cut + p, side="right")
    cnt = l1 - l0
    k = np.repeat(np.arange(ca.size), cnt)
    l = np.concatenate([np.arange(a, b) for a, b in zip(l0, l1)]) if k.size else np.zeros(0, np.int64)
    d = ca[k] - cb[l]

    def density(u):
        au = np.abs(u)
        return np.where(au <= q, 1.0 / hi_w, np.clip(p - au, 0.0, None) / (ha * hb))

    pieces = [(-p, -q), (-q, q), (q, p)] if q > 0 else [(-p, 0.0), (0.0, p)]
    ks, ls, ss, ws = [], [], [], []
    for u_lo, u_hi in pieces:
        # breakpoints: s = 0, s = -cut, s = cut, clipped into the piece
        br = np.stack([np.full_like(d, u_lo), np.clip(-d, u_lo, u_hi), np.clip(-cut - d, u_lo, u_hi),
                       np.clip(cut - d, u_lo, u_hi), np.full_like(d, u_hi)], axis=1)
        br.sort(axis=1)
        for j in range(4):
            u0, u1 = br[:, j], br[:, j + 1]
            f0, f1 = density(u0), density(u1)
            W = 0.5 * (f0 + f1) * (u1 - u0)
            with np.errstate(invalid="ignore", divide="ignore"):
                uc = u0 + (u1 - u0) * (f0 + 2 * f1) / (3 * (f0 + f1))
            sc = d + uc
            ok = (W > 0) & (np.abs(d + 0.5 * (u0 + u1)) <= cut) & (sc != 0.0)
            ks.append(k[ok])
            ls.append(l[ok])
            ss.append(sc[ok])
            ws.append(W[ok] * np.abs(sc[ok]))
    return (np.concatenate(ks).astype(np.int64), np.concatenate(ls).astype(np.int64), np.concatenate(ss),
            np.concatenate(ws))


@dataclass
class Operator:
    """Precomputed geometry of the discrete operator for one model and grid.

    ``h`` (per species), ``centres`` and ``faces`` (a row per species) are each species'
    grid; species of equal radius share one.
    """

    M: int
    h: np.ndarray
    centres: np.ndarray
    faces: np.ndarray
    A: np.ndarray  # central migration matrix (ns M x ns M); used by flux="central"
    pairs: list  # (a, b, k_idx, l_idx, w, t0, f)
    vf: list = field(default_factory=list)  # per species: v at the interior faces
    flux: str = DEFAULT_FLUX


def build_operator(model: Model, cells: int = DEFAULT_CELLS, flux: str = DEFAULT_FLUX) -> Operator:
    """Migration face velocities and collision redistribution arrays on ``cells`` cells."""
    if flux not in FLUXES:
        raise ValueError(f"flux must be one of {FLUXES}, got {flux!r}")
    H = model.H
    M = int(cells)
    if M < 8:
        raise ValueError("cells must be >= 8")
    sp = model.species
    ns = len(sp)
    radii = model.radii
    # each species' grid on its accessible region [r, H - r]
    region = {a: accessible(H, radii[a]) for a in sp}
    hs = np.array([(region[a][1] - region[a][0]) / M for a in sp])
    faces = np.array([np.linspace(*region[a], M + 1) for a in sp])
    cs = 0.5 * (faces[:, 1:] + faces[:, :-1])
    A = np.zeros((ns * M, ns * M)) if flux == "central" else np.zeros((0, 0))
    vfs = []
    for q, a in enumerate(sp):
        vf = model.velocity[a](faces[q, 1:-1])  # interior faces k+1/2, k = 0..M-2
        vfs.append(vf)
        if flux != "central":
            continue
        o = q * M
        k = np.arange(M - 1)
        h = hs[q]
        # dN_k/dt -= F_{k+1/2}; dN_{k+1}/dt += F_{k+1/2}; F = vf (N_k + N_{k+1}) / (2h)
        A[o + k, o + k] -= vf / (2 * h)
        A[o + k, o + k + 1] -= vf / (2 * h)
        A[o + k + 1, o + k] += vf / (2 * h)
        A[o + k + 1, o + k + 1] += vf / (2 * h)
    pairs = []
    for qa, a in enumerate(sp):
        lo, hi = region[a]
        c, h = cs[qa], hs[qa]
        eta = wall_factor(c, H, radii[a])
        for qb, b in enumerate(sp):
            cut, sigma = model.cutoff(a, b), model.cross_section(a, b)
            if radii[a] == radii[b]:
                # one grid: the offsets are whole cells m h (the hat of half-width h)
                m, s, w = offset_nodes(h, cut)
                kk = np.repeat(np.arange(M), m.size)
                ll = kk - np.tile(m, M)
                ok = (ll >= 0) & (ll < M)
                kk, ll = kk[ok], ll[ok]
                ss, ww = np.tile(s, M)[ok], np.tile(w, M)[ok]
            else:
                kk, ll, ss, ww = pair_offset_nodes(c, h, cs[qb], hs[qb], cut)
            if sigma != 1.0:
                ww = ww * sigma
            D = model.displacement[a + b](np.abs(ss))
            yt = c[kk] + np.sign(ss) * eta[kk] * D
            # wall rule: mirror at the wall-contact planes
            yt = np.where(yt < lo, 2 * lo - yt, yt)
            yt = np.where(yt > hi, 2 * hi - yt, yt)
            yt = np.clip(yt, lo, hi)
            u = (yt - c[0]) / h
            t0 = np.clip(np.floor(u).astype(np.int64), 0, M - 2)
            f = np.clip(u - t0, 0.0, 1.0)
            pairs.append((qa, qb, kk.copy(), ll.copy(), ww.copy(), t0, f))
    return Operator(M=M, h=hs, centres=cs, faces=faces, A=A, pairs=pairs, vf=vfs, flux=flux)


def positive_slope(N, floor=0.0):
    """Cell slopes s_k = 2 c N_k / sqrt(4 N_k^2 + c^2 + eps^2) of the "positive" flux and ds_k/dN_{k-1, k, k+1}.

    c = (N_{k+1} - N_{k-1})/2 (Fromm 1968), one-sided in the end cells; s is a
    smooth clip of c to |s| <= 2 N_k (s = c (1 - c^2/(8 N_k^2) + ...) where the
    density is resolved), so both face values N_k +- s/2 are >= 0.

    ``floor`` = eps (>= 0), a density scale far below any resolved one: where N_k
    and c are both below it (a region the migration has emptied, holding only
    round-off of either sign) s -> 2 c N_k / eps -> 0, the first-order upwind
    flux, whose linearisation is stable.  Without it s and its Jacobian there are
    ratios of round-off (ds/dN_k = 2 (c/R)^3 takes any value in [-2, 2]), and the
    Jacobian's eigenvalues at such a state are those of a random
    upwind/downwind mix, some with Re > 0 that the dynamics never shows.
    """
    M = N.size
    c = np.empty(M)
    dc = np.zeros((M, 3))
    c[1:-1] = 0.5 * (N[2:] - N[:-2])
    dc[1:-1, 0], dc[1:-1, 2] = -0.5, 0.5
    c[0], c[-1] = N[1] - N[0], N[-1] - N[-2]
    dc[0, 1], dc[0, 2], dc[-1, 0], dc[-1, 1] = -1.0, 1.0, -1.0, 1.0
    R = np.hypot(np.hypot(2.0 * N, c), floor)  # no underflow for tiny densities
    on = R > 0
    Rs = np.where(on, R, 1.0)
    s = np.where(on, 2.0 * c * N / Rs, 0.0)
    # ds/dc = 2 N (4 N^2 + eps^2) / R^3, ds/dN = 2 c (c^2 + eps^2) / R^3
    u, w, e = N / Rs, c / Rs, floor / Rs
    ds_dc = np.where(on, 2.0 * u * (4.0 * u * u + e * e), 0.0)
    ds_dN = np.where(on, 2.0 * w * (w * w + e * e), 0.0)
    ds = ds_dc[:, None] * dc
    ds[:, 1] += ds_dN
    return s, ds


def _upwind_migration(vf, h, N, F, J, o, with_jacobian):
    """Add the upwind-reconstructed migration term of one species (cells o..o+M-1) to F and J."""
    M = N.size
    # the floor scales with the species' mean cell number, a constant of the motion, so
    # within the zero-sum subspace (the march, the stability analysis) J is exact
    s, ds = positive_slope(N, DENSITY_FLOOR * abs(N.sum()) / M)
    k = np.arange(M - 1)  # face k+1/2 between cells k and k+1
    up = vf > 0
    # face value and the cells it depends on
    phi = np.where(up, N[k] + 0.5 * s[k], N[k + 1] - 0.5 * s[k + 1])
    G = vf * phi / h
    F[o + k] -= G
    F[o + k + 1] += G
    if not with_jacobian:
        return
    # dphi/dN over the stencil: upwind cell j = k (v > 0) or k + 1 (v < 0), cells j-1..j+1
    j = np.where(up, k, k + 1)
    sign = np.where(up, 0.5, -0.5)
    for off in (-1, 0, 1):
        col = j + off
        val = sign * ds[j, off + 1] + (off == 0)
        ok = (col >= 0) & (col < M) & (val != 0)
        g = vf[ok] * val[ok] / h
        np.add.at(J, (o + k[ok], o + col[ok]), -g)
        np.add.at(J, (o + k[ok] + 1, o + col[ok]), g)


def residual(op: Operator, model: Model, N, scale, with_jacobian=True):
    """F(N) = migration(N) + C(N) and its Jacobian (dense)."""
    ns = len(model.species)
    M = op.M
    if op.flux == "central":
        F = op.A @ N
        J = op.A.copy() if with_jacobian else np.zeros((1, 1))
    else:
        F = np.zeros(ns * M)
        J = np.zeros((ns * M, ns * M)) if with_jacobian else np.zeros((1, 1))
        for q in range(ns):
            _upwind_migration(op.vf[q], op.h[q], N[q * M:(q + 1) * M], F, J, q * M, with_jacobian)
    for qa, qb, kk, ll, w, t0, f in op.pairs:
        a, b = model.species[qa], model.species[qb]
        K.collision_assemble(N[qa * M:(qa + 1) * M], N[qb * M:(qb + 1) * M], scale[a + b], kk, ll, w, t0, f,
                             F, J, qa * M, qb * M, with_jacobian)
    assert F.size == ns * M
    return F, J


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


# ------------------------------------------------------------------ stability


def reduced_jacobian(J, M, ns):
    """J restricted to the zero-sum subspace of each species (see module docstring).

    Returns R (ns (M - 1) square) in the basis e_k - e_{last(a)}, k < M - 1 per species.
    """
    keep = np.concatenate([np.arange(q * M, (q + 1) * M - 1) for q in range(ns)])
    R = J[np.ix_(keep, keep)].copy()
    for q in range(ns):
        last = (q + 1) * M - 1
        cols = slice(q * (M - 1), (q + 1) * (M - 1))
        R[:, cols] -= J[keep, last][:, None]
    return R


def lift(x, M, ns):
    """Zero-sum full vector from reduced coordinates (inverse of the basis map of :func:`reduced_jacobian`)."""
    x = np.asarray(x)
    out = np.zeros(ns * M, dtype=x.dtype)
    for q in range(ns):
        xq = x[q * (M - 1):(q + 1) * (M - 1)]
        out[q * M:(q + 1) * M - 1] = xq
        out[(q + 1) * M - 1] = -xq.sum()
    return out


def stability(J, M, ns, k=6):
    """Eigenvalues of the mass-constrained Jacobian nearest 0 (ARPACK shift-invert about 0).

    Parameters
    ----------
    J : (ns M, ns M) array
        Jacobian at a steady state.
    M, ns : int
        Cells and species.
    k : int
        Eigenvalues requested (those nearest 0; the largest real part is among
        them unless an eigenvalue with Re > 0 lies farther from 0 than the k-th
        nearest, which the tests check against a dense eigensolve).

    Returns
    -------
    dict with ``eigenvalues`` (complex, by decreasing real part), ``max_eig``
    (largest real part), ``stable`` (max_eig <= ZERO_EIG), ``slowest_stable_eig``
    and ``relaxation_strain`` (1/|Re| of the slowest stable mode),
    ``unstable_mode`` (full zero-sum real vector of the largest-Re eigenvalue
    when it is positive, else None) and ``wall_time_s``.
    """
    from scipy.sparse.linalg import eigs

    t0 = time.perf_counter()
    R = reduced_jacobian(J, M, ns)
    n = R.shape[0]
    k = int(min(k, n - 2))
    method = "arpack shift-invert, sigma = 0"
    with one_blas_thread(), warnings.catch_warnings():
        warnings.simplefilter("error", sla.LinAlgWarning)  # a singular R: the LU is useless
        try:
            # a fixed start vector: without one ARPACK draws it from a process-wide random
            # state, so the result depended on the eigensolves run before in the process (seen:
            # the dense case's march ended on another unstable state after other tests)
            v0 = np.random.default_rng(12345).standard_normal(n)
            lam, vec = eigs(R, k=k, sigma=0.0, which="LM", tol=1e-12, maxiter=50 * n, v0=v0)
            if not np.all(np.isfinite(lam)):
                raise ValueError("non-finite eigenvalues")
        except (RuntimeError, ValueError, sla.LinAlgWarning):
            # R singular at sigma = 0 (e.g. no migration and no collisions) or ARPACK
            # failed: the dense eigensolve, O(n^3)
            lam, vec = sla.eig(R)
            method = "dense (shift-invert failed)"
    order = np.argsort(-lam.real)
    lam, vec = lam[order], vec[:, order]
    max_eig = float(lam[0].real)
    stable_re = lam.real[lam.real < -ZERO_EIG]
    slow = float(stable_re.max()) if stable_re.size else float("nan")
    mode = None
    if max_eig > ZERO_EIG:
        mode = lift(vec[:, 0].real, M, ns)
    return {
        "eigenvalues": lam,
        "max_eig": max_eig,
        "stable": bool(max_eig <= ZERO_EIG),
        "slowest_stable_eig": slow,
        "relaxation_strain": float(1.0 / abs(slow)) if np.isfinite(slow) else float("inf"),
        "unstable_mode": mode,
        "method": method,
        "wall_time_s": time.perf_counter() - t0,
    }


def confirm_instability(op, model, N, scale, st, steps: int = 4, amplitude: float = 1e-4) -> dict:
    """Whether the dynamics dN/dt = F(N) grow along a mode that the eigen-analysis calls unstable.

    The eigenvalues are those of the Jacobian; the dynamics are those of F.  Where the two part
    (a Jacobian taken at round-off densities), a positive eigenvalue is no instability of the
    master equation.  Test: the state N* perturbed along the mode, N* + d0, and N* itself are
    both advanced by ``steps`` implicit Euler steps of dt = 1/(2 lambda) in time (each step
    solved by Newton on F to round-off, so it follows F, not the Jacobian); a mode of the
    dynamics with rate mu grows by g = 1/(1 - mu dt) a step (2 for mu = lambda; below 1 for
    every stable mode, the scheme being A-stable).  The measured rate is mu = (1 - 1/g)/dt with
    g = (|N_p - N_u|_1 / |d0|_1)^(1/steps) (the unperturbed run takes out the drift of a state
    that is a root only to the solve tolerance); confirmed when mu >= lambda / 2.

    d0 is the mode restricted to admissible perturbations: zero in the cells whose density is
    below the flux's floor (a density cannot go negative there), each species' sum restored
    in proportion to N, scaled so that N* + d0 >= N*/2 and |d0| <= ``amplitude`` max N*.

    Returns
    -------
    dict ``claimed`` (lambda, per strain), ``measured`` (mu, per strain), ``strain`` (of the
    runs), ``growth`` (|N_p - N_u| / |d0| at the end), ``confirmed``, ``wall_time_s``.
    """
    t0 = time.perf_counter()
    lam = float(st["max_eig"])
    M, ns = op.M, len(model.species)
    d = np.array(st["unstable_mode"], float)
    for q in range(ns):
        sl = slice(q * M, (q + 1) * M)
        Nq, dq = N[sl], d[sl]
        empty = Nq < DENSITY_FLOOR * abs(Nq.sum()) / M
        dq[empty] = 0.0
        full = np.where(empty, 0.0, Nq)
        dq -= full * dq.sum() / full.sum()
    dt = 0.5 / lam
    out = dict(claimed=lam, measured=-math.inf, strain=steps * dt, growth=0.0, confirmed=False)
    if not np.any(d):
        return dict(out, wall_time_s=time.perf_counter() - t0)
    neg = d < 0
    room = np.min(0.5 * N[neg] / -d[neg]) if np.any(neg) else math.inf
    d *= min(amplitude * np.abs(N).max() / np.abs(d).max(), room)
    # each step resolved to 1e-4 of the perturbation
    ends = [_implicit_euler(op, model, x, scale, dt, steps, 1e-4 * np.abs(d).sum()) for x in (N, N + d)]
    growth = float(np.abs(ends[1] - ends[0]).sum() / np.abs(d).sum())
    measured = (1.0 - growth ** (-1.0 / steps)) / dt if growth > 0 else -math.inf
    return dict(out, measured=float(measured), growth=growth, confirmed=bool(measured >= 0.5 * lam),
                wall_time_s=time.perf_counter() - t0)


def _implicit_euler(op, model, N, scale, dt, steps, tol, newton=40):
    """``steps`` implicit Euler steps N_{n+1} = N_n + dt F(N_{n+1}), each by Newton until its update
    is below ``tol`` in the 1-norm (G = y - N_n - dt F(y) itself stalls at dt times F's round-off,
    amplified along a slow mode by 1/(1 - lambda dt))."""
    M, ns = op.M, len(model.species)
    keep = np.concatenate([np.arange(q * M, (q + 1) * M - 1) for q in range(ns)])
    eye = np.eye(keep.size)
    x = np.array(N, float)
    norm = np.abs(x).sum()
    for _ in range(steps):
        y = x.copy()
        dy = x
        for _ in range(newton):
            F, J = residual(op, model, y, scale)
            G = y - x - dt * F
            with one_blas_thread():
                dy = lift(sla.solve(eye / dt - reduced_jacobian(J, M, ns), G[keep] / dt), M, ns)
            y = y - dy
            if np.abs(dy).sum() < tol:
                break
        else:
            raise NotConverged(f"master equation: an implicit Euler step (dt {dt:.3g}) of the check of an "
                               f"unstable mode did not converge (last update {np.abs(dy).sum() / norm:.3g} "
                               f"of |N|)")
        x = y
    return x


# ------------------------------------------------------------------ solver


def _bin_means(v, lo, hi, edges):
    """Means over the bins ``edges`` of a density constant on len(v) equal cells of [lo, hi]
    (its integral, exact at the cell faces, interpolated linearly between them)."""
    cum = np.concatenate([[0.0], np.cumsum(v)]) * (hi - lo) / len(v)
    return np.diff(np.interp(edges, np.linspace(lo, hi, len(v) + 1), cum)) / np.diff(edges)


@dataclass
class MasterResult:
    """Steady state of the master equation.

    ``nhat[sp]`` on cell centres ``y``: n_a / (X_a n0), the paper's normalisation
    (mean 1 over the whole slit, H/(H - 2r) over [r, H - r]); ``dhat[sp]``.  Species of
    unequal radii have a grid each: ``y`` then has a row per species.
    ``stability`` (or None): :func:`stability` of the returned state;
    ``symmetric``: when the symmetric root was unstable, its d-hat and
    stability (the returned state is then the stable, symmetry-broken one).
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
    flux: str = DEFAULT_FLUX
    stability: dict = None
    symmetric: dict = None
    grid: dict = None

    @property
    def symmetry_broken(self):
        return self.symmetric is not None

    def binned(self, n_bins):
        """n-hat averaged over ``n_bins`` equal bins of [1, H-1] (as the sampler's; of unequal
        radii: of [r_min, H - r_min], the largest accessible region)."""
        if self.y.ndim == 2:
            edges = np.linspace(*accessible(self.model.H, min(self.model.radii.values())), n_bins + 1)
            return {a: _bin_means(self.nhat[a], *accessible(self.model.H, self.model.radii[a]), edges)
                    for a in self.model.species}
        M = self.y.size
        if M % n_bins:
            lo, hi = accessible(self.model.H)
            edges = np.linspace(lo, hi, n_bins + 1)
            return {a: _bin_means(v, lo, hi, edges) for a, v in self.nhat.items()}
        return {a: v.reshape(n_bins, M // n_bins).mean(axis=1) for a, v in self.nhat.items()}

    def to_dict(self, n_bins=None):
        sp = self.model.species
        d = {
            "model": "master",
            "species": list(sp),
            "xf": self.model.xf,
            **({"fractions": self.model.fraction} if self.model.fraction is not None else {}),
            "xi": self.model.xi, "case": self.model.case, "n0": self.n0, "H": self.model.H,
            "delta_cut": self.model.delta_cut,
            "n_particles": self.n_particles,
            "cells": self.cells,
            "flux": self.flux,
            "dhat": {a: float(self.dhat[a]) for a in sp},
            "dhat_err": {a: 0.0 for a in sp},
            **({} if self.model.radius is None else {"radii": self.model.radii}),
            "nhat": {"y": (self.y.tolist() if self.y.ndim == 1 else
                           {a: self.y[q].tolist() for q, a in enumerate(sp)}),
                     **{a: self.nhat[a].tolist() for a in sp}},
            "nhat_normalisation": "n/(X_a n0): mean 1 over 0<y<H, H/(H-2a) over a<=y<=H-a",
            "nhat_symmetrized": False,
            "converged": bool(self.converged),
            "residual": float(self.residual),
            "steps": int(self.steps),
            "pseudo_time": float(self.pseudo_time),
            "min_density": float(self.min_density),
            "wall_time_s": float(self.wall_time_s),
            "symmetry_broken": bool(self.symmetry_broken),
        }
        if self.grid is not None:
            d["dhat_grid_err"] = {a: float(self.grid["dhat_grid_err"][a]) for a in sp}
            d["grid_error"] = {k: self.grid[k] for k in ("cells", "dhat", "method", "same_branch", "asymmetry",
                                                          "wall_time_s")}
        if self.stability is not None:
            d["stability"] = _stability_json(self.stability)
            d["advised_strain"] = d["stability"]["advised_strain"]
        if self.symmetric is not None:
            d["symmetric"] = {"dhat": {a: float(v) for a, v in self.symmetric["dhat"].items()},
                              **_stability_json(self.symmetric["stability"])}
            d["stable"] = {"dhat": d["dhat"], **d["stability"]}
        if n_bins:
            b = self.binned(n_bins)
            y = obs.bin_centres(self.model.H, n_bins, min(self.model.radii.values()))
            d["nhat_binned"] = {"y": y.tolist(), **{a: b[a].tolist() for a in sp}}
        return d


def _finite_or_none(x):
    return float(x) if math.isfinite(x) else None


def _stability_json(st):
    """JSON of :func:`stability` (strict JSON: no NaN/inf, None instead)."""
    lam = st["eigenvalues"][:12]
    tau = st["relaxation_strain"]
    return {
        "max_eig": float(st["max_eig"]),
        "stable": bool(st["stable"]),
        "eigenvalues_re": [float(x) for x in lam.real],
        "eigenvalues_im": [float(x) for x in lam.imag],
        "slowest_stable_eig": _finite_or_none(st["slowest_stable_eig"]),
        "relaxation_strain": _finite_or_none(tau),
        "escape_strain": float(1.0 / st["max_eig"]) if st["max_eig"] > ZERO_EIG else None,
        "advised_strain": float(STRAIN_PER_TAU * tau) if math.isfinite(tau) else None,
        "method": st["method"],
        "wall_time_s": float(st["wall_time_s"]),
        # a positive eigenvalue that the dynamics did not confirm (confirm_instability), and the check
        "unconfirmed_max_eig": _finite_or_none(st.get("unconfirmed_max_eig", float("nan"))),
        "confirmation": None if st.get("confirmation") is None else
        {k: (_finite_or_none(v) if isinstance(v, float) else v) for k, v in st["confirmation"].items()},
    }


def _march(op, model, N, scale, tol, max_steps, dt0, dt_cap=None, cap_until=1e-3):
    """Pseudo-transient continuation from N; returns (N, F, J, res, steps, pseudo_time).

    ``dt_cap``: upper bound on dt until the residual has fallen ``cap_until``
    times below its largest value in the march (used to follow an unstable mode).
    """
    norm = N.sum()
    F, J = residual(op, model, N, scale)
    res = np.abs(F).sum() / norm
    peak = res
    dt, t_pseudo, steps = dt0 if dt_cap is None else min(dt0, dt_cap), 0.0, 0
    M, ns = op.M, len(model.species)
    keep = np.concatenate([np.arange(q * M, (q + 1) * M - 1) for q in range(ns)])
    eye = np.eye(keep.size)
    while res >= tol:
        if steps >= max_steps:
            raise NotConverged(f"master equation not converged after {steps} steps (residual {res:.3g})")
        # the step in the zero-sum subspace (reduced_jacobian): each species' number is
        # conserved to rounding whatever dt, and the matrix stays regular as dt -> inf
        with one_blas_thread():
            x = sla.solve(eye / dt - reduced_jacobian(J, M, ns), F[keep], check_finite=True)
        N = N + lift(x, M, ns)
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
        peak = max(peak, res)
        if dt_cap is not None:
            if res > cap_until * peak:
                dt = min(dt, dt_cap)
            else:
                dt_cap = None
    return N, F, J, res, steps, t_pseudo


def _observables(op, model, N):
    """n-hat (paper's normalisation) and d-hat of each species from cell numbers N."""
    M = op.M
    radii = model.radii
    nhat, dhat = {}, {}
    for q, a in enumerate(model.species):
        # cell average of |y - H/2| for piecewise-constant density (exact also for the
        # cell that straddles the centreline when M is odd)
        fa, fb = op.faces[q, :-1] - model.H / 2, op.faces[q, 1:] - model.H / 2
        dist = np.where(fa * fb < 0, (fa**2 + fb**2) / (2 * op.h[q]), np.abs(op.centres[q] - model.H / 2))
        Na = N[q * M:(q + 1) * M]
        # n_k / n0^a with n_k = N_k / h and n0^a = sum(N) / H (mean over the whole slit)
        nhat[a] = Na / Na.sum() * M * slit_factor(model.H, radii[a])
        dhat[a] = float(2.0 * (Na * dist).sum() / (Na.sum() * model.H))
    return nhat, dhat


def _orient(mode, op, model):
    """Sign of an unstable mode: the suspension's centroid moves to +y (else its largest entry > 0)."""
    M, ns = op.M, len(model.species)
    shift = sum(((op.centres[q] - model.H / 2) * mode[q * M:(q + 1) * M]).sum() for q in range(ns))
    if abs(shift) > 1e-12 * np.abs(mode).sum() * model.H:
        return mode if shift > 0 else -mode
    return mode if mode[np.argmax(np.abs(mode))] > 0 else -mode


def _unconfirmed(st, lam, check):
    """The stability of a state whose positive eigenvalue ``lam`` the dynamics did not confirm:
    stable, with the eigenvalue and the check beside it."""
    return dict(st, stable=True, unconfirmed_max_eig=float(lam), confirmation=check)


def solve(model: Model, n0: float, cells: int = DEFAULT_CELLS, n_particles=None, tol: float = 1e-11,
          max_steps: int = 400, dt0: float = 20.0, N_init=None, flux: str = DEFAULT_FLUX,
          stability_check: bool = True, follow_unstable: bool = True, n_eigs: int = 6) -> MasterResult:
    """March the discrete master equation to its steady state; check and ensure its stability.

    Parameters
    ----------
    model : hmc.model.Model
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
        Per march (the symmetric solve and, if needed, the march from it).
    dt0 : float
        First pseudo-time step (strain).
    N_init : array or None
        Start (default: uniform, symmetric).
    flux : {"positive", "central"}
        Migration face flux (module docstring).
    stability_check : bool
        Eigen-analysis of the steady state (:func:`stability`).
    follow_unstable : bool
        When the state is unstable, march along the unstable mode to the stable
        state and return that (``symmetric`` keeps the unstable root's d-hat).
    n_eigs : int
        Eigenvalues computed.

    Raises
    ------
    NotConverged if not converged in ``max_steps`` (also when the march from an
    unstable state ends on another one whose instability the dynamics confirm);
    FloatingPointError on NaN;
    ValueError on bad input.
    """
    if not (n0 > 0 and math.isfinite(n0)):
        raise ValueError(f"n0 must be > 0, got {n0}")
    if n_particles is not None and (int(n_particles) != n_particles or n_particles < 2):
        raise ValueError(f"N_p must be an integer >= 2, got {n_particles}")
    t_start = time.perf_counter()
    op = build_operator(model, cells, flux)
    tot, scale = _scales(model, n_particles, n0)
    sp = model.species
    M, ns = op.M, len(sp)
    if N_init is None:
        N = np.concatenate([np.full(M, tot[a] / M) for a in sp])
    else:
        N = np.asarray(N_init, float).copy()
        if N.shape != (ns * M,):
            raise ValueError(f"N_init must have {ns * M} entries, got {N.shape}")
    N, F, J, res, steps, t_pseudo = _march(op, model, N, scale, tol, max_steps, dt0)
    st, sym = None, None
    if stability_check:
        st = stability(J, M, ns, n_eigs)
        if not st["stable"] and follow_unstable:
            check = confirm_instability(op, model, N, scale, st)
            if not check["confirmed"]:
                # the Jacobian's positive eigenvalue is not the dynamics': the symmetric state stays
                st = _unconfirmed(st, st["max_eig"], check)
            else:
                _, dsym = _observables(op, model, N)
                sym = {"dhat": dsym, "stability": dict(st, confirmation=check), "N": N}
                mode = _orient(st["unstable_mode"], op, model)
                N1 = N + 1e-3 * np.abs(N).max() / np.abs(mode).max() * mode
                N, F, J, res, s2, t2 = _march(op, model, N1, scale, tol, max_steps, dt0=0.5 / st["max_eig"],
                                              dt_cap=0.5 / st["max_eig"])
                steps, t_pseudo = steps + s2, t_pseudo + t2
                st = stability(J, M, ns, n_eigs)
                if asymmetry(N, M, ns) <= ASYMMETRIC:
                    # the march along the mode came back to the symmetric state
                    st = _unconfirmed(st, sym["stability"]["max_eig"], check)
                    sym = None
                elif not st["stable"]:
                    again = confirm_instability(op, model, N, scale, st)
                    if again["confirmed"]:
                        raise NotConverged(
                            f"master equation: no stable steady state: the march from the unstable "
                            f"symmetric state ended on another state whose mode grows in time too "
                            f"(eigenvalue {st['max_eig']:.3g}, measured {again['measured']:.3g} per strain)")
                    st = _unconfirmed(st, st["max_eig"], again)
    nhat, dhat = _observables(op, model, N)
    return MasterResult(y=_cell_centres(op, model), nhat=nhat, dhat=dhat, N=N, converged=True, residual=float(res), steps=steps,
                        pseudo_time=t_pseudo, wall_time_s=time.perf_counter() - t_start, cells=M,
                        min_density=float(N.min() / N.max()), model=model, n0=float(n0), n_particles=n_particles,
                        flux=flux, stability=st, symmetric=sym)


def transient(model: Model, n0: float, strain: float, every: float = 1.0, cells: int = DEFAULT_CELLS,
              nhat_init=None, n_particles=None, flux: str = DEFAULT_FLUX, rtol: float = 1e-8) -> dict:
    """The master equation in time, dN/dt = F(N), from an initial profile to ``strain``.

    The same discrete operator as :func:`solve` (conservative: the number of each
    species is a linear invariant of F), integrated by the variable-order BDF method
    (``scipy.integrate.solve_ivp``, method "BDF", with the exact Jacobian), which keeps
    linear invariants to round-off (every linear multistep method does): the
    migration terms are stiff on fine grids, so an explicit scheme would need a step
    of the cell crossing time.

    Parameters
    ----------
    model, n0, cells, n_particles, flux : as for :func:`solve`
    strain : final strain (> 0)
    every : strain between the recorded states (the last one lands on ``strain``)
    nhat_init : None for the uniform start over [a, H - a] (the suspension runs' start),
        else {species: (y, nhat)} sampled profiles, linearly interpolated to the cell
        centres and rescaled to the species' number (only the shape is used)
    rtol : relative tolerance of the integrator (absolute: rtol times the largest N)

    Returns
    -------
    dict with ``strain`` (T,), ``dhat`` {species: (T,)}, ``nhat`` {species: (T, cells)}
    on ``y`` (cell centres), ``mass_error`` (largest relative change of a species'
    number over the run), ``rhs_evaluations``, ``jacobians`` and ``wall_time_s``.
    """
    from scipy.integrate import solve_ivp

    if not (strain > 0 and math.isfinite(strain)):
        raise ValueError(f"strain must be > 0, got {strain}")
    if not (every > 0 and math.isfinite(every)):
        raise ValueError(f"every must be > 0, got {every}")
    if not (n0 > 0 and math.isfinite(n0)):
        raise ValueError(f"n0 must be > 0, got {n0}")
    t_start = time.perf_counter()
    op = build_operator(model, cells, flux)
    tot, scale = _scales(model, n_particles, n0)
    sp = model.species
    M = op.M
    parts = []
    for a in sp:
        if nhat_init is None:
            shape = np.ones(M)
        else:
            if a not in nhat_init:
                raise ValueError(f"nhat_init has no profile of species {a!r}")
            y, v = (np.asarray(x, float) for x in nhat_init[a])
            if y.ndim != 1 or y.shape != v.shape or y.size < 2 or np.any(np.diff(y) <= 0):
                raise ValueError(f"nhat_init[{a!r}]: need increasing y and a value per y")
            if not (np.all(np.isfinite(v)) and np.all(v >= 0) and v.sum() > 0):
                raise ValueError(f"nhat_init[{a!r}]: values must be finite, >= 0 and not all 0")
            shape = np.interp(op.centres[sp.index(a)], y, v)
        parts.append(shape / shape.sum() * tot[a])
    N0 = np.concatenate(parts)
    times = np.arange(0.0, strain, every)
    times = np.append(times[times < strain - 1e-9 * strain], strain)

    def rhs(t, N):
        return residual(op, model, N, scale, with_jacobian=False)[0]

    def jac(t, N):
        return residual(op, model, N, scale)[1]

    sol = solve_ivp(rhs, (0.0, strain), N0, method="BDF", t_eval=times, jac=jac, rtol=rtol,
                    atol=rtol * float(N0.max()))
    if not sol.success:
        raise NotConverged(f"master equation in time: the integrator failed at strain "
                           f"{sol.t[-1]:.4g}: {sol.message}")
    Ns = sol.y.T
    if not np.all(np.isfinite(Ns)):
        raise FloatingPointError("master equation in time: non-finite densities")
    dhat = {a: [] for a in sp}
    nhat = {a: [] for a in sp}
    for N in Ns:
        nh, dh = _observables(op, model, N)
        for a in sp:
            dhat[a].append(dh[a])
            nhat[a].append(nh[a])
    mass = np.array([[N[q * M:(q + 1) * M].sum() for q in range(len(sp))] for N in Ns])
    return dict(strain=sol.t, y=_cell_centres(op, model), dhat={a: np.array(v) for a, v in dhat.items()},
                nhat={a: np.array(v) for a, v in nhat.items()},
                mass_error=float(np.abs(mass / mass[0] - 1).max()), rhs_evaluations=int(sol.nfev),
                jacobians=int(sol.njev),
                wall_time_s=time.perf_counter() - t_start, cells=M, n0=float(n0))


def _cell_centres(op, model):
    """The cell centres: one array (M,) for species of one radius, else a row per species."""
    return op.centres[0] if model.equal_radii else op.centres


def restrict(N, M, ns):
    """Cell numbers on M/2 cells: the fine cells summed in pairs (conserves each species)."""
    return np.concatenate([N[q * M:(q + 1) * M].reshape(M // 2, 2).sum(axis=1) for q in range(ns)])


def grid_error(res: MasterResult, tol: float = 1e-11, max_steps: int = 400) -> dict:
    """Grid error of ``res.dhat``: the same solve on ``cells``/2, Richardson (order 2).

    The coarse solve starts from ``res.N`` summed over pairs of cells, so it
    lands on the same branch (the symmetry-broken one too).  Sets and returns
    ``res.grid`` = {cells, dhat (coarse, fine), dhat_grid_err, method, wall_time_s}.
    """
    M = res.cells
    if M % 2 or M < 16:
        raise ValueError(f"grid error needs an even number of cells >= 16, got {M}")
    t0 = time.perf_counter()
    ns = len(res.model.species)
    coarse = solve(res.model, res.n0, M // 2, res.n_particles, tol=tol, max_steps=max_steps,
                   N_init=restrict(res.N, M, ns), flux=res.flux, stability_check=False)
    sp = res.model.species
    af, ac = asymmetry(res.N, M, ns), asymmetry(coarse.N, M // 2, ns)
    res.grid = {
        "cells": [M // 2, M],
        "dhat": {a: [float(coarse.dhat[a]), float(res.dhat[a])] for a in sp},
        "dhat_grid_err": {a: abs(res.dhat[a] - coarse.dhat[a]) / 3.0 for a in sp},
        "method": "Richardson, order 2: |d(M) - d(M/2)|/3",
        # both symmetric or both symmetry-broken; if not, the estimate compares two branches
        "same_branch": bool((af > ASYMMETRIC) == (ac > ASYMMETRIC)),
        "asymmetry": [ac, af],
        "wall_time_s": time.perf_counter() - t0,
    }
    return res.grid


def asymmetry(N, M, ns):
    """|N - mirror(N)|_1 / |N|_1 over all species (0 for a state symmetric about H/2)."""
    d = sum(np.abs(N[q * M:(q + 1) * M] - N[q * M:(q + 1) * M][::-1]).sum() for q in range(ns))
    return float(d / np.abs(N).sum())


def grid_convergence(model: Model, n0: float, cells=(64, 128, 256), n_particles=None, flux: str = DEFAULT_FLUX):
    """d-hat on successively refined grids and the observed order of convergence.

    Returns dict with ``cells``, ``dhat`` (per species lists) and ``order``
    (per species, from the last three grids: log2(|d1 - d2| / |d2 - d3|)).
    """
    res = [solve(model, n0, c, n_particles, flux=flux) for c in cells]
    out = {"cells": list(cells), "dhat": {}, "order": {}}
    for a in model.species:
        d = [r.dhat[a] for r in res]
        out["dhat"][a] = d
        if len(d) >= 3:
            e1, e2 = abs(d[-3] - d[-2]), abs(d[-2] - d[-1])
            out["order"][a] = float(np.log2(e1 / e2)) if e2 > 0 else float("inf")
    return out


def extrapolated(model: Model, n0: float, cells: int = DEFAULT_CELLS, n_bins: int = 40, n_particles=None,
                 flux: str = DEFAULT_FLUX):
    """Richardson extrapolation of d-hat and binned n-hat from ``cells``/2 and ``cells``.

    The scheme is second order (see :func:`grid_convergence`), so
    f = (4 f_h - f_2h)/3; ``*_grid_err`` = |f - f_h| estimates the grid error
    left in the single-grid result.  ``cells`` must be even.
    """
    if cells % 2:
        raise ValueError("cells must be even")
    fine = solve(model, n0, cells, n_particles, flux=flux)
    coarse = solve(model, n0, cells // 2, n_particles, flux=flux, N_init=restrict(fine.N, cells, len(model.species)),
                   stability_check=False)
    bf, bc = fine.binned(n_bins), coarse.binned(n_bins)
    out = {"cells": [cells // 2, cells], "dhat": {}, "dhat_grid_err": {}, "nhat": {}, "nhat_grid_err": {},
           "y": obs.bin_centres(model.H, n_bins, min(model.radii.values()))}
    for a in model.species:
        d = (4 * fine.dhat[a] - coarse.dhat[a]) / 3
        out["dhat"][a] = d
        out["dhat_grid_err"][a] = abs(d - fine.dhat[a])
        n = (4 * bf[a] - bc[a]) / 3
        out["nhat"][a] = n
        out["nhat_grid_err"][a] = np.abs(n - bf[a])
    out["fine"] = fine
    return out
