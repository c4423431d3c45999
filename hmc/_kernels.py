"""Numba kernels of the HMC sampler and of the master-equation operator.

Flat ``@kernel`` functions on plain arrays; each has a plain-NumPy/Python
reference (``*_ref``) that ``tests/hmc/test_kernels.py`` compares it with.

Equations
---------
* Migration between events, dy/dt = v(y), with v piecewise linear through nodes
  x_k.  On a segment v = v_0 + b (y - y_0) and the exact solution is
  y(t) = y_0 + v_0 expm1(b t)/b; the time to reach the segment end y_e is
  log(v(y_e)/v_0)/b.  Marching segment by segment is exact up to rounding (no step
  size), and a zero of v inside a segment is approached, never crossed.
* Exact Poisson process of pair collisions (Koura 1986; Bird 1994, ch. 11): the
  pair (i, j) of species (a, b) collides at rate sigma_ab |y_i - y_j|/L for
  |y_i - y_j| <= cut_ab (cross-section factor and cut-off of the pair, 1 and delta_cut
  at equal radii; :mod:`hmc.model`).  The majorant rate per pair is
  c_max/L, c_max = max sigma_ab cut_ab, so candidates arrive at total rate
  Lambda = N(N-1)/2 c_max/L with exponential waiting times (ziggurat,
  Marsaglia & Tsang 2000; resolution 2**-32 of a layer width), the pair is
  uniform, and it is accepted with probability sigma_ab |delta|/c_max where
  |delta| <= cut_ab (null-collision thinning).  Particles are advanced lazily (only when drawn, and all at
  observation times), which is exact because v depends on y only.
* Collision: y_i += sign(y_i - y_j) eta(y_i) Delta^{ab}(|delta|), likewise for j
  with Delta^{ba}; eta = 1 - exp(-(d_w - r)/r) on the capsule's radius r (Kumar & Graham
  2012 at r = a; :func:`wall_factor`, its one definition).
* Wall rule: a collision that would put a centre outside [r, H - r] (its species'
  wall-contact planes; [1, H - 1] at r = a) is mirrored at the plane
  (y -> 2r - y, or 2(H - r) - y) and counted; migration that reaches y = r or H - r
  stops there (zero flux) and is counted.
* Master equation collision operator (finite volumes), see :mod:`hmc.master`.
"""

from __future__ import annotations

import functools
import math

import numba
import numpy as np

from margio.tables import A_RADIUS

# One shared setting: cached (every workflow job is a fresh process) and GIL-free
# so that independent replicas run on threads.
kernel = functools.partial(numba.njit, cache=True, nogil=True)
# the small helpers of the inner loop are also inlined at the Numba-IR level
# (measured ~20 % faster candidate loop)
kernel_inline = functools.partial(numba.njit, cache=True, nogil=True, inline="always")



def wall_factor(y, H, radius=A_RADIUS):
    """Wall damping of collision displacements, eta = 1 - exp(-(d_w - r)/r), d_w = min(y, H - y).

    The one definition of eta (Kumar & Graham 2012, at the reference radius r = a; a capsule
    of radius r is damped over its own size, zero at its wall contact d_w = r).  ``radius``:
    r in units of a, a number or an array broadcast with ``y``.  NumPy ufuncs only, so the same
    source runs on arrays (the master equation, the references) and, compiled as
    :data:`wall_factor_jit`, on one centre inside :func:`simulate`.  It lives in this
    file because numba's cache is keyed on the source file of the kernel that inlines
    it: an edit here recompiles :func:`simulate`, an edit elsewhere would not.
    """
    return 1.0 - np.exp(-((np.minimum(y, H - y) - radius) / radius))


wall_factor_jit = kernel_inline(wall_factor)

# counters returned by simulate()
C_CANDIDATES, C_ACCEPTED, C_QUICK_REJECT, C_WALL_COLLISION, C_WALL_MIGRATION, C_OBS = range(6)


# SplitMix64 (Steele, Lea & Flood 2014): passes BigCrush, one 64-bit word of state,
# a few ns per draw (numba's np.random costs ~12 ns, which dominated the loop).
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
_S32 = np.uint64(32)
_LOW32 = np.uint64(0xFFFFFFFF)
_TWO53 = 1.0 / 9007199254740992.0


@kernel_inline
def splitmix(state):
    """Next (state, 64-bit output) of SplitMix64."""
    state = np.uint64(state) + _GOLDEN  # cast: an int64 state would promote to float
    z = state
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return state, z ^ (z >> _S31)


@kernel_inline
def uniform(state):
    """(state, u) with u uniform on [0, 1) (53 random bits)."""
    state, z = splitmix(state)
    return state, float(z >> _S11) * _TWO53


@kernel_inline
def pair(state, n):
    """(state, i, j): a uniform ordered pair i != j of 0..n-1 from one draw.

    Multiply-shift on the two 32-bit halves (Lemire 2019); the bias is below
    n / 2**32 (< 1e-7 for n < 400), far under any statistical resolution here.
    """
    state, z = splitmix(state)
    i = np.int64(((z >> _S32) * np.uint64(n)) >> _S32)
    j = np.int64(((z & _LOW32) * np.uint64(n - 1)) >> _S32)
    if j >= i:
        j += 1
    return state, i, j


# Ziggurat for unit exponentials (Marsaglia & Tsang 2000, "The ziggurat method for
# generating random variables", J. Stat. Softw. 5(8)): 256 layers; ~99 % of draws
# cost one 64-bit word, a table look-up and a compare, instead of a log.
ZIG_R = 7.69711747013104972  # start of the tail
ZIG_V = 3.949659822581572e-3  # area of each layer


@kernel
def zig_tables():
    """(ke, we, fe): layer thresholds (in units of 2**-32), widths and densities."""
    m2 = 4294967296.0
    ke = np.zeros(256, dtype=np.uint64)
    we = np.zeros(256)
    fe = np.zeros(256)
    de = ZIG_R
    te = de
    q = ZIG_V / math.exp(-de)
    ke[0] = np.uint64((de / q) * m2)
    ke[1] = np.uint64(0)
    we[0] = q / m2
    we[255] = de / m2
    fe[0] = 1.0
    fe[255] = math.exp(-de)
    for i in range(254, 0, -1):
        de = -math.log(ZIG_V / de + math.exp(-de))
        ke[i + 1] = np.uint64((de / te) * m2)
        te = de
        fe[i] = math.exp(-de)
        we[i] = de / m2
    return ke, we, fe


@kernel_inline
def exponential(state, ke, we, fe):
    """(state, e) with e a unit exponential (ziggurat; low byte = layer, high word = position)."""
    state, z = splitmix(state)
    iz = np.int64(z & np.uint64(255))
    jz = z >> _S32
    if jz < ke[iz]:
        return state, float(jz) * we[iz]
    while True:
        if iz == 0:  # the tail beyond ZIG_R is again exponential
            state, u = uniform(state)
            return state, ZIG_R - math.log(1.0 - u)
        x = float(jz) * we[iz]
        state, u = uniform(state)
        if fe[iz] + u * (fe[iz - 1] - fe[iz]) < math.exp(-x):
            return state, x
        state, z = splitmix(state)
        iz = np.int64(z & np.uint64(255))
        jz = z >> _S32
        if jz < ke[iz]:
            return state, float(jz) * we[iz]


@kernel_inline
def segment(x, n, q):
    """Index k with x[k] <= q <= x[k+1], clamped to [0, n - 2] (binary search)."""
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) >> 1
        if x[mid] <= q:
            lo = mid
        else:
            hi = mid
    return lo


@kernel
def interp(x, v, n, q):
    """Piecewise-linear interpolation, held constant outside [x[0], x[n-1]]."""
    if q <= x[0]:
        return v[0]
    if q >= x[n - 1]:
        return v[n - 1]
    k = segment(x, n, q)
    return v[k] + (v[k + 1] - v[k]) * (q - x[k]) / (x[k + 1] - x[k])


@kernel_inline
def locate(x, n, q, k):
    """Segment index of q, walking from a previous index k (cheap for small moves)."""
    if k < 0 or k > n - 2:
        return segment(x, n, q)
    while k > 0 and q < x[k]:
        k -= 1
    while k < n - 2 and q > x[k + 1]:
        k += 1
    return k


@kernel
def slopes(x, v, n):
    """Per-segment slopes (v[k+1] - v[k]) / (x[k+1] - x[k]) (precomputed: no division in the loop)."""
    b = np.zeros(max(n - 1, 1))
    for k in range(n - 1):
        b[k] = (v[k + 1] - v[k]) / (x[k + 1] - x[k])
    return b


@kernel_inline
def flow_k(x, v, bs, n, y, t, k):
    """Exact solution of dy/dt = v(y) after time t from segment k; (y, k, hit_wall).

    ``bs`` are the segment slopes (:func:`slopes`).  ``x[0]`` and ``x[n-1]`` are
    the wall-contact planes: a particle reaching one stops there and
    ``hit_wall`` is 1 (0 if it was there already).
    """
    if t <= 0.0:
        return y, k, 0
    while True:
        xl = x[k]
        xr = x[k + 1]
        b = bs[k]
        vy = v[k] + b * (y - xl)
        if vy == 0.0:
            return y, k, 0
        if b == 0.0:
            ynew = y + vy * t
        else:
            ynew = y + vy * math.expm1(b * t) / b
        # the exact trajectory is monotone: if its end point is in the segment it
        # never left it (common case, no log needed)
        if xl <= ynew <= xr:
            return ynew, k, 0
        if vy > 0.0:
            target = xr
            vt = v[k + 1]
        else:
            target = xl
            vt = v[k]
        if vt * vy <= 0.0:
            # a zero of v lies between y and the segment end (then b < 0): approached
            # only; clamp the rounding so that the segment is not left
            return min(max(ynew, xl), xr), k, 0
        if b == 0.0:
            tau = (target - y) / vy
        else:
            tau = math.log(vt / vy) / b
        t -= tau
        moved = target != y
        y = target
        if vy > 0.0:
            if k == n - 2:
                return y, k, 1 if moved else 0
            k += 1
        else:
            if k == 0:
                return y, k, 1 if moved else 0
            k -= 1
        if t <= 0.0:
            return y, k, 0


@kernel
def flow(x, v, n, y, t):
    """Exact solution of dy/dt = v(y) after time t; returns (y, hit_wall)."""
    y, k, h = flow_k(x, v, slopes(x, v, n), n, y, t, segment(x, n, y))
    return y, h


@kernel_inline
def interp_fast(x, v, bs, n, q, inv_dx):
    """:func:`interp` with a guessed start index (O(1) on near-uniform nodes)."""
    if q <= x[0]:
        return v[0]
    if q >= x[n - 1]:
        return v[n - 1]
    k = locate(x, n, q, int((q - x[0]) * inv_dx))
    return v[k] + bs[k] * (q - x[k])


@kernel_inline
def reflect(y, lo, hi):
    """Mirror a centre that left [lo, hi] at the wall-contact plane; (y, count)."""
    if y < lo:
        y = 2.0 * lo - y
        if y > hi:  # only for absurd displacements (> H - 2); keep it inside
            y = hi
        return y, 1
    if y > hi:
        y = 2.0 * hi - y
        if y < lo:
            y = lo
        return y, 1
    return y, 0


def simulate(y, sp, ns, vx, vv, vn, dx, dv, dn, rad, cut, sig, H, L, n_obs, obs_every, n_bins, block,
             seed, migrate, displace, record_cap):
    """Run the exact HMC process from configuration ``y`` (modified in place) in one call.

    :class:`Simulation` with a single :meth:`Simulation.advance` to ``n_obs``: the same process,
    bit for bit, as any split of the run into chunks.

    Parameters
    ----------
    y, sp : float64[N], int64[N]
        Positions (each in its species' [rad, H - rad]) and species index (0..ns-1).
    vx, vv, vn : float64[ns, m], float64[ns, m], int64[ns]
        Velocity nodes/values/lengths per species.
    dx, dv, dn : float64[ns*ns, m], ..., int64[ns*ns]
        Delta^{ab}(delta) nodes/values/lengths, pair index a*ns + b.
    rad : float64[ns]
        Rest radius of each species: its centres lie in [rad, H - rad] (velocity nodes span it).
    cut, sig : float64[ns*ns]
        Collision cut-off offset and cross-section factor of each ordered pair.
    n_obs, obs_every : int, float
        Observations at t = obs_every, 2 obs_every, ..., n_obs obs_every.
    n_bins, block : int
        Histogram bins over [min rad, H - min rad] ([1, H - 1] at equal radii a); histograms
        summed over ``block`` observations.
    seed : int
        Initial SplitMix64 state (uint64).
    migrate, displace : bool
        Switch migration / collision displacements off (for tests).
    record_cap : int
        Store the times of the first ``record_cap`` accepted collisions.

    Returns
    -------
    dsum : float64[n_obs, ns]      sum over the species of |y - H/2| at each observation
    hist : int64[n_blocks, ns, n_bins]
    counts : int64[6]              see the C_* constants
    times : float64[record_cap]
    """
    run = Simulation(y, sp, ns, vx, vv, vn, dx, dv, dn, rad, cut, sig, H, L, n_obs, obs_every, n_bins, block,
                     seed, migrate, displace, record_cap)
    run.advance(n_obs)
    return run.dsum, run.hist, run.counts, run.times


class Simulation:
    """The HMC process as a resumable state: :meth:`advance` runs it up to an observation.

    The compiled kernel (:func:`simulate_chunk`) returns to Python at the observation asked
    for, so a long run can be cut into chunks that a Ctrl-C or a stop request falls between;
    everything the process carries from one candidate to the next (positions, the lazy
    clocks, the random state, the pending candidate time) is kept here, so the chunks
    together are the one-call run bit for bit.  Arguments as :func:`simulate`.
    """

    def __init__(self, y, sp, ns, vx, vv, vn, dx, dv, dn, rad, cut, sig, H, L, n_obs, obs_every, n_bins, block,
                 seed, migrate, displace, record_cap):
        self.y, self.sp = y, sp
        geometry = tuple(np.ascontiguousarray(g, dtype=np.float64) for g in (rad, cut, sig))
        self.model = (ns, vx, vv, vn, dx, dv, dn) + geometry + (float(H), float(L))
        self.n_obs, self.obs_every, self.n_bins, self.block = int(n_obs), float(obs_every), int(n_bins), int(block)
        self.flags = (bool(migrate), bool(displace), int(record_cap))
        n_blocks = (self.n_obs + self.block - 1) // self.block
        self.dsum = np.zeros((self.n_obs, ns))
        self.hist = np.zeros((n_blocks, ns, self.n_bins), dtype=np.int64)
        self.counts = np.zeros(6, dtype=np.int64)
        self.times = np.zeros(int(record_cap))
        self.tlast = np.zeros(y.shape[0])
        self.kseg = start_segments(y, sp, vx, vn)
        self.rng = np.array([seed], dtype=np.uint64)
        self.clock = np.zeros(1)                     # time of the last candidate drawn
        self.marks = np.zeros(3, dtype=np.int64)     # observations made, collisions recorded, pending

    @property
    def observations(self) -> int:
        return int(self.marks[0])

    def advance(self, obs_stop: int) -> None:
        """Run until ``obs_stop`` observations are made (at most ``n_obs``)."""
        migrate, displace, record_cap = self.flags
        simulate_chunk(self.y, self.sp, *self.model, self.n_obs, self.obs_every,
                       self.n_bins, self.block, migrate, displace, record_cap, int(min(obs_stop, self.n_obs)),
                       self.rng, self.clock, self.marks, self.tlast, self.kseg, self.dsum, self.hist, self.counts,
                       self.times)


@kernel
def start_segments(y, sp, vx, vn):
    """The velocity table segment of each particle (the kernel's lazy-update hint)."""
    N = y.shape[0]
    kseg = np.empty(N, dtype=np.int64)
    for p in range(N):
        kseg[p] = segment(vx[sp[p]], vn[sp[p]], y[p])
    return kseg


@kernel
def simulate_chunk(y, sp, ns, vx, vv, vn, dx, dv, dn, rad, cut, sig, H, L, n_obs, obs_every, n_bins, block,
                   migrate, displace, record_cap, obs_stop, rng, clock, marks, tlast, kseg, dsum, hist, counts,
                   times):
    """Advance the HMC process (the state in ``y``, ``rng``, ``clock``, ``marks``, ``tlast``,
    ``kseg`` and the accumulators, all modified in place) until ``obs_stop`` observations are made.

    A chunk that ends at an observation before the last keeps the candidate time already
    drawn as pending (``marks[2]``), so the next chunk goes on exactly where this one stopped.
    """
    state = rng[0]
    t = clock[0]
    iobs = marks[0]
    n_rec = marks[1]
    pending = marks[2] != 0
    N = y.shape[0]
    rmin = rad[0]
    for a in range(ns):
        rmin = min(rmin, rad[a])
    lo, hi = rmin, H - rmin  # the histogram's range: the largest accessible region
    half = 0.5 * H
    bw = (hi - lo) / n_bins
    vb = np.zeros(vx.shape)
    for a in range(ns):
        vb[a, : max(vn[a] - 1, 1)] = slopes(vx[a], vv[a], vn[a])
    db = np.zeros(dx.shape)
    dinv = np.zeros(dx.shape[0])
    for p in range(dx.shape[0]):
        db[p, : max(dn[p] - 1, 1)] = slopes(dx[p], dv[p], dn[p])
        dinv[p] = (dn[p] - 1) / (dx[p, dn[p] - 1] - dx[p, 0])
    vmax = 0.0
    for a in range(ns):
        for k in range(vn[a]):
            vmax = max(vmax, abs(vv[a, k]))
    if not migrate:
        vmax = 0.0
    cmax = 0.0
    smax = 0.0
    cutmax = 0.0
    for p in range(ns * ns):
        cmax = max(cmax, sig[p] * cut[p])
        smax = max(smax, sig[p])
        cutmax = max(cutmax, cut[p])
    lam = 0.5 * N * (N - 1) * cmax / L
    inv_lam = 1.0 / lam  # a multiply in the loop: a division's latency is on its critical path
    ke, we, fe = zig_tables()
    next_obs = (iobs + 1) * obs_every
    while iobs < n_obs:
        if pending:
            pending = False
        else:
            state, e = exponential(state, ke, we, fe)
            t += e * inv_lam
        while t >= next_obs and iobs < n_obs:
            # observation: bring everybody to next_obs
            for p in range(N):
                a = sp[p]
                if migrate:
                    y[p], kseg[p], h = flow_k(vx[a], vv[a], vb[a], vn[a], y[p], next_obs - tlast[p], kseg[p])
                    counts[C_WALL_MIGRATION] += h
                tlast[p] = next_obs
                dsum[iobs, a] += abs(y[p] - half)
                b = int((y[p] - lo) / bw)
                if b >= n_bins:
                    b = n_bins - 1
                if b < 0:
                    b = 0
                hist[iobs // block, a, b] += 1
            iobs += 1
            counts[C_OBS] += 1
            next_obs = (iobs + 1) * obs_every
            if iobs >= obs_stop and iobs < n_obs:
                pending = True
                break
        if pending or iobs >= n_obs:
            break
        state, i, j = pair(state, N)
        state, u = uniform(state)
        # accept with probability sigma |delta|/c_max: iff thresh < sigma |delta|, |delta| <= cut
        thresh = u * cmax
        counts[C_CANDIDATES] += 1
        if migrate:
            # rigorous bounds of |delta| without moving anybody decide most
            # candidates (a null collision changes nothing, so nobody need move); with
            # the largest sigma and cut-off of any pair, so that no species is looked up
            bound = vmax * ((t - tlast[i]) + (t - tlast[j])) * (1.0 + 1e-9) + 1e-12
            stale = abs(y[i] - y[j])
            if smax * (stale + bound) <= thresh or stale - bound > cutmax:
                counts[C_QUICK_REJECT] += 1
                continue
        ai = sp[i]
        aj = sp[j]
        pij = ai * ns + aj
        cij = cut[pij]
        sij = sig[pij]
        if migrate:
            y[i], kseg[i], h = flow_k(vx[ai], vv[ai], vb[ai], vn[ai], y[i], t - tlast[i], kseg[i])
            counts[C_WALL_MIGRATION] += h
            y[j], kseg[j], h = flow_k(vx[aj], vv[aj], vb[aj], vn[aj], y[j], t - tlast[j], kseg[j])
            counts[C_WALL_MIGRATION] += h
            tlast[i] = t
            tlast[j] = t
        d = abs(y[i] - y[j])
        if sij * d <= thresh or d > cij:
            continue
        counts[C_ACCEPTED] += 1
        if n_rec < record_cap:
            times[n_rec] = t
            n_rec += 1
        if displace:
            if y[i] > y[j]:
                s = 1.0
            elif y[i] < y[j]:
                s = -1.0
            else:
                state, u = uniform(state)
                s = 1.0 if u < 0.5 else -1.0
            pji = aj * ns + ai
            Di = interp_fast(dx[pij], dv[pij], db[pij], dn[pij], d, dinv[pij])
            Dj = interp_fast(dx[pji], dv[pji], db[pji], dn[pji], d, dinv[pji])
            ri = rad[ai]
            rj = rad[aj]
            ei = wall_factor_jit(y[i], H, ri)
            ej = wall_factor_jit(y[j], H, rj)
            yi = y[i] + s * ei * Di
            yj = y[j] - s * ej * Dj
            y[i], h = reflect(yi, ri, H - ri)
            counts[C_WALL_COLLISION] += h
            y[j], h = reflect(yj, rj, H - rj)
            counts[C_WALL_COLLISION] += h
            kseg[i] = locate(vx[ai], vn[ai], y[i], kseg[i])
            kseg[j] = locate(vx[aj], vn[aj], y[j], kseg[j])
    rng[0] = state
    clock[0] = t
    marks[0] = iobs
    marks[1] = n_rec
    marks[2] = 1 if pending else 0




# --------------------------------------------------------------------------- master


@kernel
def collision_assemble(Na, Nb, scale, k_idx, l_idx, w, t0, f, F, J, oa, ob, with_jacobian):
    """Add the (a, b) collision term to F and its Jacobian to J (dense).

    Node q moves rate r = scale w_q Na[k_q] Nb[l_q] out of cell k_q of species a
    and deposits it at cells t0_q (fraction 1 - f_q) and t0_q + 1 (fraction f_q).
    Rows/columns of species a start at ``oa``, of species b at ``ob``.
    """
    for q in range(k_idx.shape[0]):
        k = k_idx[q]
        l = l_idx[q]
        t = t0[q]
        g = f[q]
        wq = scale * w[q]
        r_own = wq * Nb[l]  # d rate / d Na[k]
        r_par = wq * Na[k]  # d rate / d Nb[l]
        r = r_own * Na[k]
        F[oa + k] -= r
        F[oa + t] += r * (1.0 - g)
        F[oa + t + 1] += r * g
        if with_jacobian:
            J[oa + k, oa + k] -= r_own
            J[oa + t, oa + k] += r_own * (1.0 - g)
            J[oa + t + 1, oa + k] += r_own * g
            J[oa + k, ob + l] -= r_par
            J[oa + t, ob + l] += r_par * (1.0 - g)
            J[oa + t + 1, ob + l] += r_par * g


# ----------------------------------------------------------------- NumPy references


def flow_ref(x, v, y, t):
    """Vectorised NumPy version of :func:`flow` (positions ``y`` after time ``t``)."""
    x = np.asarray(x, float)
    v = np.asarray(v, float)
    y = np.array(y, dtype=float, ndmin=1)
    t = np.broadcast_to(np.asarray(t, float), y.shape).copy()
    hit = np.zeros(y.shape, dtype=np.int64)
    n = x.size
    k = np.clip(np.searchsorted(x, y, side="right") - 1, 0, n - 2)
    active = t > 0
    for _ in range(2 * n + 2):
        if not active.any():
            break
        xl, xr = x[k], x[k + 1]
        b = (v[k + 1] - v[k]) / (xr - xl)
        vy = v[k] + b * (y - xl)
        right = vy > 0
        target = np.where(right, xr, xl)
        vt = np.where(right, v[k + 1], v[k])
        with np.errstate(divide="ignore", invalid="ignore"):
            stop = active & ((vy == 0) | (vt * vy <= 0))
            safe_b = np.where(b == 0, 1.0, b)
            tau = np.where(b == 0, (target - y) / np.where(vy == 0, 1.0, vy),
                           np.log(np.where(stop, 1.0, vt / np.where(vy == 0, 1.0, vy))) / safe_b)
            inside = active & ~stop & (tau > t)
            arrive = active & ~stop & ~inside
            move = stop | inside
            dy = np.where(b == 0, vy * t, vy * np.expm1(b * t) / safe_b)
        y = np.where(move & (vy != 0), y + dy, y)
        active &= ~move
        wall = arrive & ((right & (k == n - 2)) | (~right & (k == 0)))
        hit += (wall & (target != y)).astype(np.int64)
        t = np.where(arrive, t - tau, t)
        y = np.where(arrive, target, y)
        active &= ~wall
        k = np.where(arrive & ~wall, np.where(right, k + 1, k - 1), k)
    return y, hit


class SplitMixRef:
    """Pure-Python SplitMix64 with the kernel's uniform() and pair()."""

    MASK = (1 << 64) - 1

    def __init__(self, seed):
        self.state = int(seed) & self.MASK
        self._zig = None

    def next(self):
        self.state = (self.state + 0x9E3779B97F4A7C15) & self.MASK
        z = self.state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & self.MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & self.MASK
        return z ^ (z >> 31)

    def random(self):
        return (self.next() >> 11) * 2.0**-53

    def exponential(self):
        """The kernel's ziggurat unit exponential, same stream."""
        if self._zig is None:
            self._zig = tuple(np.asarray(a) for a in zig_tables())
        ke, we, fe = self._zig
        z = self.next()
        iz, jz = z & 255, z >> 32
        if jz < int(ke[iz]):
            return jz * float(we[iz])
        while True:
            if iz == 0:
                return ZIG_R - np.log(1.0 - self.random())
            x = jz * float(we[iz])
            if fe[iz] + self.random() * (fe[iz - 1] - fe[iz]) < np.exp(-x):
                return x
            z = self.next()
            iz, jz = z & 255, z >> 32
            if jz < int(ke[iz]):
                return jz * float(we[iz])

    def pair(self, n):
        z = self.next()
        i = ((z >> 32) * n) >> 32
        j = ((z & 0xFFFFFFFF) * (n - 1)) >> 32
        return i, j + (j >= i)


def simulate_ref(y, sp, ns, vcurves, dcurves, rad, cut, sig, H, L, n_obs, obs_every, n_bins, block,
                 seed, migrate=True, displace=True):
    """Eager Python reference of :func:`simulate` (same random stream).

    Every particle is moved at every candidate (no lazy update, no quick
    rejection), with :func:`flow_ref`; ``vcurves[a]`` and ``dcurves[a*ns+b]`` are
    (x, v) node arrays.  Meant for short runs only.
    """
    rng = SplitMixRef(seed)
    y = np.array(y, dtype=float)
    N = y.size
    rad, cut, sig = (np.asarray(g, dtype=float) for g in (rad, cut, sig))
    lo, hi = float(rad.min()), H - float(rad.min())
    bw = (hi - lo) / n_bins
    dsum = np.zeros((n_obs, ns))
    hist = np.zeros(((n_obs + block - 1) // block, ns, n_bins), dtype=np.int64)
    counts = np.zeros(6, dtype=np.int64)
    cmax = float((sig * cut).max())
    inv_lam = 1.0 / (0.5 * N * (N - 1) * cmax / L)  # the kernel's arithmetic, bit for bit
    t_now, t, iobs = 0.0, 0.0, 0

    def advance(to):
        if migrate:
            for a in range(ns):
                m = sp == a
                y[m], h = flow_ref(vcurves[a][0], vcurves[a][1], y[m], to - t_now)
                counts[C_WALL_MIGRATION] += h.sum()

    while iobs < n_obs:
        t += rng.exponential() * inv_lam
        while t >= (iobs + 1) * obs_every and iobs < n_obs:
            to = (iobs + 1) * obs_every
            advance(to)
            t_now = to
            for a in range(ns):
                m = sp == a
                dsum[iobs, a] = np.abs(y[m] - H / 2).sum()
                b = np.clip(((y[m] - lo) / bw).astype(int), 0, n_bins - 1)
                np.add.at(hist[iobs // block, a], b, 1)
            iobs += 1
            counts[C_OBS] += 1
        if iobs >= n_obs:
            break
        i, j = rng.pair(N)
        thresh = rng.random() * cmax
        counts[C_CANDIDATES] += 1
        advance(t)
        t_now = t
        d = abs(y[i] - y[j])
        pij = sp[i] * ns + sp[j]
        if sig[pij] * d <= thresh or d > cut[pij]:
            continue
        counts[C_ACCEPTED] += 1
        if displace:
            s = np.sign(y[i] - y[j])
            if s == 0:
                s = 1.0 if rng.random() < 0.5 else -1.0
            ai, aj = sp[i], sp[j]
            Di = np.interp(d, *dcurves[ai * ns + aj])
            Dj = np.interp(d, *dcurves[aj * ns + ai])
            eta = wall_factor(y[[i, j]], H, rad[[ai, aj]])
            new = np.array([y[i] + s * eta[0] * Di, y[j] - s * eta[1] * Dj])
            for q, p in enumerate((i, j)):
                yy = new[q]
                plo, phi = rad[sp[p]], H - rad[sp[p]]
                if yy < plo or yy > phi:
                    counts[C_WALL_COLLISION] += 1
                    yy = np.clip(2 * plo - yy if yy < plo else 2 * phi - yy, plo, phi)
                y[p] = yy
    return dsum, hist, counts, y


def collision_assemble_ref(Na, Nb, scale, k_idx, l_idx, w, t0, f, size, oa, ob):
    """NumPy reference of :func:`collision_assemble` starting from zeros: (F, J)."""
    F = np.zeros(size)
    J = np.zeros((size, size))
    r_own = scale * w * Nb[l_idx]
    r_par = scale * w * Na[k_idx]
    r = r_own * Na[k_idx]
    np.add.at(F, oa + k_idx, -r)
    np.add.at(F, oa + t0, r * (1 - f))
    np.add.at(F, oa + t0 + 1, r * f)
    for rows, vals in ((oa + k_idx, -1.0), (oa + t0, 1 - f), (oa + t0 + 1, f)):
        np.add.at(J, (rows, oa + k_idx), r_own * vals)
        np.add.at(J, (rows, ob + l_idx), r_par * vals)
    return F, J
