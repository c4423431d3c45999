"""Statistics of correlated time series: burn-in, correlation time, errors of the mean.

* burn-in: MSER-5 (White 1997; White, Cobb & Spratt 2000), the truncation point
  d* minimising the squared standard error of the mean of the remaining
  5-observation batch means, searched over the first half of the series;
* integrated autocorrelation time tau_int = 1 + 2 sum_t rho(t), with Sokal's
  automatic window (smallest W with W >= 5 tau_int(W)) (Sokal 1997);
* error of the mean of a stationary correlated series: non-overlapping batch means
  (Flyvbjerg & Petersen 1989; Bird 1994 uses the same for DSMC sampling).  The
  batches must be much longer than tau_int or the error is underestimated, so
  the sampler uses n_b = clip(n / (10 tau_int), 4, 20) batches and flags runs
  shorter than 40 tau_int as unreliable;
* the slow-mode error of a mean over members (particles) that each keep a memory
  longer than the mean's own tau_int (:func:`slow_mode_error`): blocks of at least
  10 times the members' median tau_int;
* the capsules' error of the same mean (:func:`member_error`): the members' own time means
  taken as independent samples (their scatter over sqrt(M)), in quadrature with the batch-means
  error of the mean series (what the members share: the collective flow); it needs no block to
  outlast the members' memory, so it holds for a run too short for the slow-mode error;
* independent replicas: mean weighted by stationary length, errors combined as
  sqrt(sum w_r^2 err_r^2), bounded below by the replicas' scatter where there are
  enough of them.

Used by the HMC sampler's replicas, by the statistics of direct suspension runs
(:mod:`hmc.suspension_runs`) and by the suspension scene's stopping rule
(:mod:`bie.scenes.suspension`): a numerical tool both packages share, like the file
contracts beside it.
"""

from __future__ import annotations

import numpy as np

N_BATCHES = 20


def finite_array(name, x):
    """``x`` as a float array; FloatingPointError naming ``name`` if any value is not finite."""
    x = np.asarray(x, dtype=float)
    if not np.all(np.isfinite(x)):
        raise FloatingPointError(f"{name}: non-finite values")
    return x


def mser(series, batch: int = 5) -> int:
    """MSER-``batch`` truncation point (in observations) of a 1-D or 2-D series.

    For a 2-D array (observations x channels) each column is treated separately
    and the largest truncation is returned, so that every channel is stationary.
    """
    x = finite_array("mser", series)
    if x.ndim == 2:
        return max(mser(x[:, c], batch) for c in range(x.shape[1]))
    nb = x.size // batch
    if nb < 4:
        return 0
    z = x[: nb * batch].reshape(nb, batch).mean(axis=1)
    # MSER statistic for truncation d (in batches): var(z[d:]) / (nb - d)
    rev = z[::-1]
    cnt = np.arange(1, nb + 1)
    s1 = np.cumsum(rev)[::-1]
    s2 = np.cumsum(rev**2)[::-1]
    m = cnt[::-1]
    var = s2 / m - (s1 / m) ** 2
    stat = var / m
    dmax = nb // 2
    d = int(np.argmin(stat[: dmax + 1]))
    return d * batch


def tau_int(series, c: float = 5.0) -> float:
    """Integrated autocorrelation time (in samples) with Sokal's window.

    For a 2-D array (samples x channels) the largest over channels.
    """
    x = finite_array("tau_int", series)
    if x.ndim == 2:
        return max(tau_int(x[:, k], c) for k in range(x.shape[1]))
    n = x.size
    if n < 8:
        return 1.0
    y = x - x.mean()
    var = y @ y / n
    if var == 0:
        return 1.0
    f = np.fft.rfft(y, 2 * n)
    acf = np.fft.irfft(f * np.conj(f))[:n] / (n * var)
    tau = 1.0 + 2.0 * np.cumsum(acf[1:])
    w = np.arange(1, n)
    ok = np.nonzero(w >= c * tau)[0]
    t = tau[ok[0]] if ok.size else tau[-1]
    return float(max(t, 1.0))


def n_batches_for(n: int, tau: float, per_tau: float = 10.0):
    """Batches of at least ``per_tau`` tau_int each, between 4 and 20; (n_b, reliable)."""
    nb = int(n // (per_tau * tau))
    return int(min(max(nb, 4), N_BATCHES)), nb >= 4


def batch_means(x, n_batches: int = N_BATCHES):
    """Mean and batch-means standard error of a stationary series (axis 0).

    Returns (mean, err); ``err`` is NaN-free and raises if fewer than 2 batches.
    """
    x = finite_array("batch_means", x)
    n = x.shape[0]
    if n < 2 * n_batches:
        n_batches = max(2, n // 2)
    if n < 2:
        raise ValueError("batch_means needs at least 2 observations")
    b = n // n_batches
    z = x[: b * n_batches].reshape((n_batches, b) + x.shape[1:]).mean(axis=1)
    mean = x[: b * n_batches].mean(axis=0)
    err = z.std(axis=0, ddof=1) / np.sqrt(n_batches)
    return mean, err


#: blocks of the slow-mode error: at least this many, each >= SLOW_PER_TAU of the slowest tau_int
SLOW_MIN_BLOCKS, SLOW_PER_TAU = 8, 10.0


def slow_mode_error(members):
    """Mean of the members' mean series and its standard error, with blocks that outlast the
    members' own memory.

    ``members`` (T, M): M series whose mean is the observable (e.g. each capsule's
    |y - H/2|/(H/2), whose mean over a species is its d-hat).  A member that keeps its state
    (a capsule that stays in its layer) carries a slow mode whose share of the mean's variance is
    small, so tau_int of the mean (:func:`tau_int`, Sokal's window) misses it while it dominates
    the error of the mean.  Here the block length is SLOW_PER_TAU times the larger of tau_int of
    the mean and the median tau_int of the members, the error is the batch-means standard error
    over those blocks (at most N_BATCHES) times the Student-t factor for one sigma
    (t_{0.8413, n_b - 1}), and it is ``reliable`` only with >= SLOW_MIN_BLOCKS blocks: a shorter
    run is flagged rather than given a small error.

    Returns
    -------
    dict with ``mean``, ``err``, ``tau`` (samples: the block's measure), ``tau_members``
    (median of the members'), ``n_blocks`` (the blocks the run holds; at least 2 are used) and
    ``reliable``.
    """
    from scipy import stats

    x = finite_array("slow_mode_error", members)
    if x.ndim != 2 or x.shape[0] < 8:
        raise ValueError("slow_mode_error needs (T >= 8, M) member series")
    mean_t = x.mean(axis=1)
    tau_m = float(np.median([tau_int(x[:, k]) for k in range(x.shape[1])]))
    tau = max(tau_int(mean_t), tau_m)
    fits = int(x.shape[0] // (SLOW_PER_TAU * tau))
    nb = min(max(fits, 2), N_BATCHES)
    mean, err = batch_means(mean_t, nb)
    return dict(mean=float(mean), err=float(err * stats.t.ppf(0.8413, nb - 1)), tau=float(tau),
                tau_members=tau_m, n_blocks=fits, reliable=bool(fits >= SLOW_MIN_BLOCKS))


def member_error(members) -> float:
    """Standard error of the mean over members (particles) from the members' own time means.

    ``members`` (T, M).  With x_m(t) = mu + c(t) + u_m(t), the u_m independent between members
    however long each keeps its state (a capsule in its layer) and c the part they share, the
    error of mean_m mean_t x_m has two parts: the scatter of the members' time means over
    sqrt(M) (u: it holds for any memory the members have, since the members are the samples)
    and the batch-means error of the mean series (c; :func:`tau_int`'s blocks, as the sampler
    takes them).  They are added in quadrature; the second also holds part of the first where
    the members change state within a block, so the sum errs on the large side there.  On the
    synthetic runs of tests/hmc/test_hmc_slow_mode_error.py (a telegraph layer mode under shared
    fast noise) its one-sigma interval covers the truth 65-78 % of the time, also where the run is
    far too short for the slow-mode error's blocks.

    Returns
    -------
    float
        The error (0 for a single member's mean: then only the second part, the series' own).
    """
    x = finite_array("member_error", members)
    if x.ndim != 2 or x.shape[0] < 8:
        raise ValueError("member_error needs (T >= 8, M) member series")
    m = x.mean(axis=0)
    between = m.std(ddof=1) / np.sqrt(m.size) if m.size > 1 else 0.0
    series = x.mean(axis=1)
    _, err = batch_means(series, n_batches_for(series.size, tau_int(series))[0])
    return float(np.hypot(between, err))


MIN_REPLICAS_FOR_SCATTER = 4


def combine(means, errs, weights=None, min_replicas: int = MIN_REPLICAS_FOR_SCATTER):
    """Combine independent estimates (replicas): weighted mean and its standard error.

    The error is sqrt(sum w_i^2 err_i^2) from the replicas' own (batch-means)
    errors; with at least ``min_replicas`` replicas (default
    ``MIN_REPLICAS_FOR_SCATTER``) it is at least the error seen in their
    scatter, sqrt(R/(R-1) sum w_i^2 (m_i - m)^2).  The
    batch-means error relies on an estimated tau_int, which a single-particle
    series underestimates (a species of one particle at N_p = 100: replica
    scatter 1.65x the reported errors over 8 replicas of 5e5 strain); the
    replicas are independent by construction, so their scatter cannot be
    fooled that way.
    """
    means = finite_array("combine", means)
    errs = finite_array("combine", errs)
    w = np.ones(means.shape[0]) if weights is None else np.asarray(weights, float)
    w = w / w.sum()
    shape = (-1,) + (1,) * (means.ndim - 1)
    w = w.reshape(shape)
    mean = (w * means).sum(axis=0)
    err = np.sqrt((w**2 * errs**2).sum(axis=0))
    r = means.shape[0]
    if r >= max(2, min_replicas):
        err = np.maximum(err, scatter_error(means, weights))
    return mean, err


def scatter_error(means, weights=None):
    """The standard error of the weighted mean seen in the replicas' scatter,
    sqrt(R/(R-1) sum w_i^2 (m_i - m)^2) (w normalised; needs R >= 2)."""
    means = finite_array("scatter_error", means)
    r = means.shape[0]
    if r < 2:
        raise ValueError(f"scatter_error: {r} replica, at least 2 needed")
    w = np.ones(r) if weights is None else np.asarray(weights, float)
    w = (w / w.sum()).reshape((-1,) + (1,) * (means.ndim - 1))
    mean = (w * means).sum(axis=0)
    return np.sqrt(r / (r - 1.0) * (w**2 * (means - mean) ** 2).sum(axis=0))


def member_memory(members):
    """Correlation, over the members, of each one's mean in the first and in the second half of
    the window ``members`` (T, M); nan for M < 3, T < 2 or no spread among the means.

    Near 0 (within ~1/sqrt(M)) when every member visits all its states within half the window;
    near 1 when the members keep theirs (capsules that keep their layers).  That memory may be
    quenched — fixed by the start and never released — which no correlation time inside the
    run sees; 3/sqrt(M) (3 sigma of independent halves) is the limit the callers apply.
    """
    x = np.asarray(members, float)
    if x.ndim != 2 or x.shape[1] < 3 or x.shape[0] < 2:
        return float("nan")
    half = x.shape[0] // 2
    a = x[:half].mean(axis=0)
    b = x[half:].mean(axis=0)
    if a.std() == 0 or b.std() == 0:
        return float("nan")
    return float(np.corrcoef(a, b)[0, 1])
