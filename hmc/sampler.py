"""Hydrodynamic Monte Carlo (HMC) sampler of the margination master equation.

Kumar & Graham (2012), "Formulation": N_p particle heights y_i in the slit, each
standing for a row of particles with mean spacing L = N_p/(n0 H) in x.  The pair
(i, j) with |delta| = |y_i - y_j| <= delta_cut collides at rate gamma-dot |delta|/L
(the footnote's nu = 0.5 int int n(y) int n(y + delta) |delta| ddelta dy dx is the
sum of these rates), which is sampled exactly with Koura's (1986) null-collision
scheme (see Bird 1994, sec. 11.1): candidates at the majorant rate
Lambda = N_p (N_p - 1)/2 * delta_cut/L with exponential waiting times, a uniform
pair, acceptance |delta|/delta_cut.  Between events every particle migrates with
dy/dt = v^{alpha,s}(y), integrated exactly (piecewise-linear v, see
:mod:`hmc._kernels`); at an accepted collision

    y_i += sign(y_i - y_j) eta(y_i) Delta^{alpha beta}(|delta|),
    y_j += sign(y_j - y_i) eta(y_j) Delta^{beta alpha}(|delta|).

Wall rule (documented, counted): a collision that would put a centre outside
[a, H - a] is mirrored at the wall-contact plane; migration reaching it stops
there.  The master equation (:mod:`hmc.master`) uses the same rule.

Initial state: centres uniform on [1, H - 1], species assigned at random.
Observation every ``obs_every`` strain units; n-hat = n_alpha/n0^alpha with n0^alpha
the species' mean density over the whole slit (mean H/(H - 2a) over a <= y <= H - a);
burn-in by MSER-5 on the d-hat series,
errors by batch means over the stationary window with batches of >= 10 integrated
autocorrelation times (``error_reliable`` is false when the window is shorter than
40 tau_int), independent replicas combined (:mod:`hmc.observables`; with >= 4
replicas the error is at least their scatter, which a one-particle species needs).

A replica runs its compiled kernel in chunks of observations (:class:`hmc._kernels.Simulation`,
bit-equal to one call) of about ``CHUNK_SECONDS`` each, so that Ctrl-C (KeyboardInterrupt)
or a stop request from another thread is acted on between chunks.
"""

from __future__ import annotations

import math
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from . import _kernels as K
from . import observables as obs
from margio import timeseries as ts
from margio.tables import FLOPPY

from .model import Model, binary_fractions, present_species

DEFAULT_OBS_EVERY = 5.0  # tau_int is ~1e3 strain: denser observation only costs time
DEFAULT_BINS = 40
NHAT_NORMALISATION = "n/(X_a n0): mean 1 over 0<y<H, H/(H-2a) over a<=y<=H-a"
#: largest |N_f/N_p - X_f| accepted: X_f is simulated as N_f = round(X_f N_p) floppy particles
XF_TOL = 1e-3
#: most observations a replica may record (strain/obs_every; memory of the d-hat series and histograms)
MAX_OBSERVATIONS = 10_000_000
#: fewest observations a replica needs (batch means and MSER-5 burn-in)
MIN_OBSERVATIONS = 40
#: most particles per replica
MAX_PARTICLES = 100_000
#: wall time of one kernel chunk (s): how long a Ctrl-C may wait; a return to Python costs ~1e-5 s
CHUNK_SECONDS = 0.2


class Stopped(KeyboardInterrupt):
    """A replica stopped between chunks because another replica's thread was interrupted."""


def species_numbers(xf, n_particles: int, species) -> dict:
    """Particles per present species: N_a = round(X_a N_p) for all but the first species,
    at least 1 of each, and the first the rest (the binary: N_f = round(X_f N_p)).

    ``xf``: the binary's floppy fraction, or a dict of the fraction of each species."""
    if len(species) == 1:
        return {species[0]: n_particles}
    frac = binary_fractions(xf)
    rest = {a: int(round(frac[a] * n_particles)) for a in species[1:]}
    rest = {a: min(max(n, 1), n_particles - len(species) + 1) for a, n in rest.items()}
    first = n_particles - sum(rest.values())
    if n_particles < len(species) or first < 1:
        raise ValueError(f"N_p = {n_particles} cannot hold one particle of each of {len(species)} species "
                         f"at fractions {frac}")
    return {species[0]: first, **rest}


def pack_model(model: Model):
    """Flat arrays for the kernel: velocity and Delta curves padded to equal length, then the
    pairs' geometry: each species' radius, each ordered pair's cut-off and cross-section factor.

    Returns ``(ns, vx, vv, vn, dx, dv, dn, rad, cut, sig)``, the model arguments of
    :func:`hmc._kernels.simulate` before ``H``."""
    sp = model.species
    ns = len(sp)
    vc = [model.velocity[a] for a in sp]
    dc = [model.displacement[a + b] for a in sp for b in sp]
    m = max(max(c.x.size for c in vc), max(c.x.size for c in dc))

    def pad(curves):
        X = np.zeros((len(curves), m))
        V = np.zeros((len(curves), m))
        n = np.zeros(len(curves), dtype=np.int64)
        for r, c in enumerate(curves):
            X[r, : c.x.size], V[r, : c.x.size], n[r] = c.x, c.v, c.x.size
            X[r, c.x.size:] = c.x[-1]
            V[r, c.x.size:] = c.v[-1]
        return X, V, n

    r = model.radii
    rad = np.array([r[a] for a in sp])
    cut = np.array([model.cutoff(a, b) for a in sp for b in sp])
    sig = np.array([model.cross_section(a, b) for a in sp for b in sp])
    return (ns,) + pad(vc) + pad(dc) + (rad, cut, sig)


def check_species_numbers(xf: float, n_particles: int, species) -> dict:
    """The species counts of :func:`species_numbers`, refused if they do not represent X_f.

    N_f = round(X_f N_p); a mixture (two species present) needs at least one
    particle of each, and |N_f/N_p - X_f| <= :data:`XF_TOL`.  Raises
    ``ValueError`` naming the X_f that N_p allows.
    """
    nums = species_numbers(xf, n_particles, species)
    if isinstance(xf, dict):
        # a species N_p cannot hold first: it is what shifts the others
        for a in sorted(species, key=lambda a: round(xf[a] * n_particles) >= 1):
            exact = xf[a] * n_particles
            if round(exact) < 1 or abs(nums[a] / n_particles - xf[a]) > XF_TOL:
                raise ValueError(f"X_{a} = {xf[a]:g} with N_p = {n_particles} would simulate {nums[a]} "
                                 f"particles of {a}, X = {nums[a] / n_particles:.4g} (|change| > "
                                 f"{XF_TOL:g}); choose N_p with X N_p an integer >= 1 for each species")
    elif len(species) == 2:
        nf_exact = xf * n_particles
        simulated = nums[FLOPPY] / n_particles
        if round(nf_exact) in (0, n_particles) or abs(simulated - xf) > XF_TOL:
            raise ValueError(f"X_f = {xf:g} with N_p = {n_particles} would simulate N_f = {nums[FLOPPY]} floppy "
                             f"particles, X_f = {simulated:.4g} (|change| > {XF_TOL:g}); choose N_p with "
                             f"X_f N_p an integer >= 1")
    return nums


def _fractions(model: Model):
    """The binary's X_f, or the fractions of a mixture of other species."""
    return model.xf if model.xf is not None else model.fractions


def check_observations(strain: float, obs_every: float) -> float:
    """strain/obs_every, refused (ValueError) outside MIN_OBSERVATIONS..MAX_OBSERVATIONS."""
    n_obs = strain / obs_every
    if n_obs < MIN_OBSERVATIONS:
        raise ValueError(f"strain/obs_every must give >= {MIN_OBSERVATIONS} observations, got {n_obs:.3g}")
    if n_obs > MAX_OBSERVATIONS:
        raise ValueError(f"strain/obs_every = {n_obs:.3g} observations > {MAX_OBSERVATIONS:.0e} "
                         f"(memory); raise obs_every")
    return n_obs


def _check(model, n0, n_particles, strain, obs_every):
    if not (n0 > 0 and math.isfinite(n0)):
        raise ValueError(f"n0 must be > 0, got {n0}")
    if int(n_particles) != n_particles or not 2 <= n_particles <= MAX_PARTICLES:
        raise ValueError(f"N_p must be an integer in 2..{MAX_PARTICLES}, got {n_particles}")
    if not (strain > 0 and math.isfinite(strain)):
        raise ValueError(f"strain must be > 0, got {strain}")
    if not (obs_every > 0 and math.isfinite(obs_every)):
        raise ValueError(f"obs_every must be > 0, got {obs_every}")
    check_observations(strain, obs_every)
    check_species_numbers(_fractions(model), int(n_particles), model.species)
    if len(model.species) == 2 and n_particles < 2:
        raise ValueError("a mixture needs N_p >= 2")


def replica(model: Model, n0: float, n_particles: int, strain: float, seed, obs_every=DEFAULT_OBS_EVERY,
            n_bins=DEFAULT_BINS, block=None, migrate=True, displace=True, record_cap=0, y0=None, stop=None,
            on_chunk=None):
    """One raw HMC trajectory (no statistics); returns a dict of arrays.

    ``seed`` is an int or a ``np.random.SeedSequence``; it fixes both the initial
    configuration and the kernel's random stream.  ``stop``: a ``threading.Event``
    whose setting ends the run between kernel chunks (:class:`Stopped`).  ``on_chunk``:
    called with the observations made so far after every chunk (progress).
    """
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(int(seed))
    k_seed = np.uint64(ss.generate_state(1, dtype=np.uint64)[0])
    rng = np.random.default_rng(ss)
    H = model.H
    nums = species_numbers(_fractions(model), n_particles, model.species)
    sp = np.concatenate([np.full(nums[a], q, dtype=np.int64) for q, a in enumerate(model.species)])
    rng.shuffle(sp)
    packed = pack_model(model)
    lo = packed[-3][sp]  # each particle's wall-contact planes [r, H - r]
    # uniform on each species' accessible region (at equal radii: uniform(1, H - 1), bit for bit)
    y = rng.uniform(lo, H - lo) if y0 is None else np.array(y0, dtype=float)
    if y.shape != (n_particles,) or np.any(y < lo) or np.any(y > H - lo):
        raise ValueError("initial positions must be N_p values, each in its species' [r, H - r]")
    L = n_particles / (n0 * H)
    n_obs = int(round(strain / obs_every))
    block = block or max(1, n_obs // 400)
    sim = K.Simulation(y, sp, *packed, H, L, n_obs, float(obs_every),
                       int(n_bins), int(block), k_seed, bool(migrate), bool(displace), int(record_cap))
    chunk = 16
    while sim.observations < n_obs:
        if stop is not None and stop.is_set():
            raise Stopped("stopped between kernel chunks")
        t = time.perf_counter()
        done = sim.observations
        sim.advance(done + chunk)
        dt = time.perf_counter() - t
        if on_chunk is not None:
            on_chunk(sim.observations)
        # the next chunk sized to CHUNK_SECONDS from this one's pace (at most x8 at a time)
        per = dt / max(sim.observations - done, 1)
        chunk = int(min(max(CHUNK_SECONDS / max(per, 1e-9), 1), 8 * chunk))
    dsum, hist, counts, times = sim.dsum, sim.hist, sim.counts, sim.times
    if not (np.all(np.isfinite(y)) and np.all(np.isfinite(dsum))):
        raise FloatingPointError("HMC produced non-finite positions")
    n_a = np.array([nums[a] for a in model.species], dtype=float)
    return dict(y=y, sp=sp, dhat=obs.dhat_from_dsum(dsum, n_a, H), hist=hist, counts=counts,
                times=times[: min(record_cap, int(counts[K.C_ACCEPTED]))], block=block, n_obs=n_obs,
                obs_every=float(obs_every), L=L, H=H, numbers=nums, rmin=float(lo.min()))


def _stationary(raw, burn_in=None, symmetrize=True):
    """Burn-in (observations, rounded up to a histogram block) and statistics."""
    block = raw["block"]
    d = ts.mser(raw["dhat"]) if burn_in is None else int(round(burn_in / raw["obs_every"]))
    b0 = -(-d // block)
    n_full = raw["n_obs"] // block  # only complete blocks for histograms
    if n_full - b0 < 4:
        raise ValueError("stationary window too short: increase strain")
    start = b0 * block
    series = raw["dhat"][start: n_full * block]
    tau = ts.tau_int(series)
    # batches of >= 10 tau_int (in whole histogram blocks so d-hat and n-hat share them)
    nb, reliable = ts.n_batches_for(n_full - b0, max(tau / block, 1.0))
    nb = min(nb, n_full - b0)
    per = (n_full - b0) // nb
    stop = start + nb * per * block
    dh, dh_err = ts.batch_means(raw["dhat"][start:stop], nb)
    # n-hat = n / n0^alpha, n0^alpha the mean over the whole slit [0, H] (mean H/(H-2) over the bins)
    nh_blocks = obs.nhat_from_counts(raw["hist"][b0:b0 + nb * per], raw["H"], raw["rmin"])
    if symmetrize:
        # the model is symmetric about H/2 (v_m antisymmetrised, eta and Delta
        # symmetric) and the bins are too: averaging y and H - y removes the
        # antisymmetric mode (particles hopping between the two walls), the
        # slowest one and the one d-hat (hence tau_int) does not see
        nh_blocks = 0.5 * (nh_blocks + nh_blocks[..., ::-1])
    nh, nh_err = ts.batch_means(nh_blocks, nb)
    return dict(burn_obs=start, burn_strain=start * raw["obs_every"], n_stat=stop - start,
                dhat=dh, dhat_err=dh_err, nhat=nh, nhat_err=nh_err, tau=tau * raw["obs_every"], n_batches=nb,
                reliable=bool(reliable))


def run(model: Model, n0: float, n_particles: int = 100, strain: float = 2e5, seed: int = 1, replicas: int = 1,
        threads: int = 1, obs_every: float = DEFAULT_OBS_EVERY, n_bins: int = DEFAULT_BINS, burn_in=None,
        migrate=True, displace=True, symmetrize=True, progress=None) -> dict:
    """Run ``replicas`` independent HMC replicas and combine them.

    Parameters
    ----------
    model : hmc.model.Model
        From :func:`hmc.model.suspension`.
    n0 : float
        Mean area number density (a^-2) of all particles.
    n_particles : int
        N_p per replica (>= 2).
    strain : float
        Simulated strain gamma-dot t per replica (including burn-in).
    seed : int
        Master seed; replica r uses child r of ``np.random.SeedSequence(seed)``.
    replicas, threads : int
        Replicas run on ``threads`` threads (GIL-free kernel).
    obs_every : float
        Strain between observations.
    n_bins : int
        Histogram bins over [1, H - 1] (of unequal radii: over the smallest radius's
        accessible region [r_min, H - r_min]).
    burn_in : float or None
        Strain to discard; None detects it (MSER-5) per replica.
    symmetrize : bool
        Report n-hat averaged over y and H - y (the model is symmetric).
    progress : callable or None
        ``progress(fraction, elapsed_s)``, called after kernel chunks (from the replicas'
        threads, one at a time) with the share of all replicas' observations made.

    Returns
    -------
    dict (JSON-ready): ``dhat``, ``dhat_err`` per species, ``nhat`` (bin centres
    ``y`` and per species values/errors), ``collisions``, ``candidates``,
    ``rejected``, ``wall_events``, ``burn_in``, ``wall_time_s`` and parameters.
    """
    _check(model, n0, n_particles, strain, obs_every)
    if replicas < 1 or threads < 1:
        raise ValueError("replicas and threads must be >= 1")
    t0 = time.perf_counter()
    seeds = np.random.SeedSequence(int(seed)).spawn(int(replicas))

    stop = threading.Event()
    n_obs = int(round(strain / obs_every))
    made = [0] * len(seeds)
    lock = threading.Lock()

    def chunk_done(r):
        def report(observations):
            with lock:
                made[r] = observations
                progress(sum(made) / (n_obs * len(made)), time.perf_counter() - t0)
        return report if progress is not None else None

    def one(r):
        raw = replica(model, n0, n_particles, strain, seeds[r], obs_every, n_bins, migrate=migrate,
                      displace=displace, stop=stop, on_chunk=chunk_done(r))
        return raw, _stationary(raw, burn_in, symmetrize)

    if threads > 1 and replicas > 1:
        with ThreadPoolExecutor(max_workers=int(threads)) as ex:
            futures = [ex.submit(one, r) for r in range(len(seeds))]
            try:
                res = [f.result() for f in futures]
            except BaseException:
                # Ctrl-C reaches this (main) thread: the workers stop at their next chunk
                stop.set()
                for f in futures:
                    f.cancel()
                raise
    else:
        res = [one(r) for r in range(len(seeds))]
    wall = time.perf_counter() - t0
    w = np.array([st["n_stat"] for _, st in res], dtype=float)
    dh, dh_err = ts.combine([st["dhat"] for _, st in res], [st["dhat_err"] for _, st in res], w)
    nh, nh_err = ts.combine([st["nhat"] for _, st in res], [st["nhat_err"] for _, st in res], w)
    counts = sum(raw["counts"] for raw, _ in res)
    sp = model.species
    raw0 = res[0][0]
    out = {
        "model": "hmc",
        "species": list(sp),
        "xf": model.xf,
        **({"fractions": model.fraction} if model.fraction is not None else {}),
        "xf_actual": None if model.xf is None else raw0["numbers"].get(FLOPPY, 0) / n_particles,
        "numbers": raw0["numbers"],
        "xi": model.xi,
        "case": model.case,
        "n0": float(n0),
        "H": model.H,
        "L": raw0["L"],
        "delta_cut": model.delta_cut,
        "n_particles": int(n_particles),
        "strain": float(strain),
        "obs_every": float(obs_every),
        "seed": int(seed),
        "replicas": int(replicas),
        "threads": int(threads),
        "dhat": {a: float(dh[q]) for q, a in enumerate(sp)},
        "dhat_err": {a: float(dh_err[q]) for q, a in enumerate(sp)},
        "dhat_replicas": {a: [float(st["dhat"][q]) for _, st in res] for q, a in enumerate(sp)},
        "nhat_symmetrized": bool(symmetrize),
        "nhat_normalisation": NHAT_NORMALISATION,
        **({} if model.radius is None else {"radii": model.radii}),
        "nhat": {"y": obs.bin_centres(model.H, n_bins, min(model.radii.values())).tolist(),
                 **{a: nh[q].tolist() for q, a in enumerate(sp)},
                 **{a + "_err": nh_err[q].tolist() for q, a in enumerate(sp)}},
        "candidates": int(counts[K.C_CANDIDATES]),
        "collisions": int(counts[K.C_ACCEPTED]),
        "rejected": int(counts[K.C_CANDIDATES] - counts[K.C_ACCEPTED]),
        "wall_events": {"collision": int(counts[K.C_WALL_COLLISION]),
                        "migration": int(counts[K.C_WALL_MIGRATION]),
                        "total": int(counts[K.C_WALL_COLLISION] + counts[K.C_WALL_MIGRATION])},
        "wall_rule": "collision beyond a or H-a mirrored at that plane; migration stops there",
        "burn_in": {"strain": [float(st["burn_strain"]) for _, st in res],
                    "max_fraction": float(max(st["burn_strain"] for _, st in res) / strain),
                    "method": "MSER-5 on d-hat" if burn_in is None else "fixed"},
        "stationary_strain": float(w.sum() * obs_every),
        "tau_int_strain": [float(st["tau"]) for _, st in res],
        "n_batches": [int(st["n_batches"]) for _, st in res],
        "error_reliable": bool(all(st["reliable"] for _, st in res)),
        "wall_time_s": wall,
    }
    _check_finite(out)
    return out


def _check_finite(d, where="result"):
    """No silent NaN: every number in the result must be finite."""
    if isinstance(d, dict):
        for k, v in d.items():
            _check_finite(v, f"{where}.{k}")
    elif isinstance(d, (list, tuple)):
        for v in d:
            _check_finite(v, where)
    elif isinstance(d, float) and not math.isfinite(d):
        raise FloatingPointError(f"non-finite value in {where}")


class ProgressLine:
    """A ``progress`` for :func:`run`: ``label: P % of STRAIN strain x R replicas, elapsed …s,
    remaining ~…s`` through ``emit`` at most every ``interval`` s of wall time, and at the end
    of a run that printed any line before."""

    def __init__(self, emit, label: str, strain: float, replicas: int, interval: float = 10.0):
        self.emit, self.label, self.interval = emit, label, float(interval)
        self.what = f"of {strain:.6g} strain x {int(replicas)} replica{'s' if replicas > 1 else ''}"
        self.last = 0.0
        self.printed = False

    def __call__(self, fraction: float, elapsed: float) -> None:
        done = fraction >= 1.0
        if elapsed - self.last < self.interval and not (done and self.printed):
            return
        self.last = elapsed
        self.printed = True
        eta = f", remaining ~{elapsed * (1.0 - fraction) / fraction:.0f} s" if 0 < fraction < 1 else ""
        self.emit(f"{self.label}: {100 * fraction:.0f} % {self.what}, elapsed {elapsed:.0f} s{eta}")


__all__ = ["run", "ProgressLine", "replica", "species_numbers", "pack_model", "present_species"]
