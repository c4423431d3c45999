"""Observables of the margination model: the centreline distance d-hat and the profile n-hat.

Definitions (Kumar & Graham 2012, Fig. 2; docs/design.md "hmc: the models"):

* d-hat_alpha = 2 d-bar_alpha / H, d-bar_alpha = mean |y - H/2| over species alpha
  (distance from the centreline, 0 at the centre, 1 - 2a/H at wall contact);
* n-hat_alpha(y) = n_alpha(y) / n0^alpha with n0^alpha = X_alpha n0 the species'
  mean areal density over the WHOLE slit 0 < y < H (the paper's definition):
  n-hat = p_alpha(y) H, p_alpha the probability density of a centre.  It averages
  to 1 over [0, H] and, since every centre lies in the accessible region
  a <= y <= H - a, to H/(H - 2a) over that region (1.245 at 2a/H = 0.197);
* d-hat at each wall: the same mean over the capsules of a species in the lower and in the upper
  half of the slit (:func:`dhat_by_wall`), whose difference between species says which species
  holds that wall's layer;
* Delta d-hat = d-hat(mixture) - d-hat(pure suspension), errors in quadrature;
* a smooth n-hat from a set of centres: Gaussian kernels reflected at the
  accessible region's ends (:func:`kernel_profile`);
* the wall layer of recorded heights: each capsule's gap to a wall, its centre height less
  its own radius, as the smallest gap and as a quantile over the capsules (:func:`wall_gaps`).

Their statistical errors are :mod:`margio.timeseries`'s.
"""

from __future__ import annotations

import numpy as np

from margio.tables import A_RADIUS, accessible

from margio.timeseries import finite_array

def dhat_from_dsum(dsum, counts, H):
    """d-hat series (observations x species) from sums of |y - H/2|."""
    return 2.0 * np.asarray(dsum) / (np.asarray(counts, float) * H)


def dhat_series(y, species, H):
    """(species kinds (S,), d-hat (T, S)) of recorded centre heights y (T, N) with ``species`` (N,):
    per record, 2 mean|y - H/2| / H over each species' particles."""
    y = np.asarray(y, dtype=float)
    sp = np.asarray(species, dtype=int)
    kinds = np.unique(sp)
    dsum = np.stack([np.abs(y[:, sp == k] - H / 2).sum(axis=1) for k in kinds], axis=1)
    return kinds, dhat_from_dsum(dsum, [(sp == k).sum() for k in kinds], H)


def dhat_by_wall(y, species, H):
    """(species kinds (S,), d-hat (T, 2, S)) of recorded centre heights ``y`` (T, N) at each wall:
    per record, 2 mean|y - H/2| / H over the capsules of each species in the lower half
    (y < H/2, index 0) and in the upper half (index 1); NaN where a half holds none of them."""
    y = np.asarray(y, dtype=float)
    sp = np.asarray(species, dtype=int)
    kinds = np.unique(sp)
    out = np.full((y.shape[0], 2, kinds.size), np.nan)
    dist = np.abs(y - H / 2)
    for h, half in enumerate((y < H / 2, y >= H / 2)):
        for j, k in enumerate(kinds):
            mask = half & (sp == k)
            count = mask.sum(axis=1)
            total = np.where(mask, dist, 0.0).sum(axis=1)
            out[:, h, j] = np.where(count > 0, 2.0 * total / (np.maximum(count, 1) * H), np.nan)
    return kinds, out


#: the quantile of the capsules' wall gaps that measures the wall layer at any N
WALL_QUANTILE = 0.1


def wall_gaps(y, species, H, radii) -> dict:
    """Two wall-layer series (T,) of recorded centre heights ``y`` (T, N) of capsules of
    ``species`` (N,) with rest radii ``radii`` (one a species kind), each capsule's gap to a wall
    less its own radius: ``min``, the smallest gap (the mean of both walls: an extreme of N
    capsules, so it falls as N grows), and ``q``, the :data:`WALL_QUANTILE` quantile over the
    capsules of each one's gap to its nearer wall (an intensive measure of how close the outer
    layer comes)."""
    y = np.asarray(y, dtype=float)
    r = np.asarray(radii, dtype=float)[np.asarray(species, dtype=int)]
    return {"min": 0.5 * (np.min(y - r, axis=1) + np.min(H - y - r, axis=1)),
            "q": np.quantile(np.minimum(y - r, H - y - r), WALL_QUANTILE, axis=1)}


def nhat_mean_accessible(H, radius=A_RADIUS):
    """Mean of n-hat over the accessible region r <= y <= H - r: H / (H - 2r) (r = a = 1 by default).

    Parameters
    ----------
    H : float
        Slit width in units of the capsule radius a.

    Returns
    -------
    float
        H / (H - 2), e.g. 1.2453 at 2a/H = 0.197; the value n-hat takes in every
        bin of a distribution that is uniform over the accessible region.
    """
    lo, hi = accessible(float(H), float(radius))
    if not hi > lo:
        raise ValueError(f"slit width H must exceed 2r = {2 * radius:g}, got {H}")
    return float(H) / (hi - lo)


def nhat_from_counts(counts, H, radius=A_RADIUS):
    """n-hat = n_alpha / n0^alpha per bin from bin counts over [r, H - r] (r = a by default).

    Parameters
    ----------
    counts : array_like
        Histogram counts, last axis = equal bins of [1, H - 1] (the centres'
        accessible region); any leading axes (blocks, species) are kept.
    H : float
        Slit width (units of a).  n0^alpha is the species' mean density over
        the whole slit [0, H], so n-hat = (count fraction / bin width) H.
    radius : float
        The bins' range is [radius, H - radius] (a species of a larger radius has no
        centres in its outer bins).

    Returns
    -------
    numpy.ndarray
        n-hat per bin: mean H/(H - 2) over the bins (:func:`nhat_mean_accessible`),
        i.e. mean 1 over [0, H] with n-hat = 0 in the excluded layers y < a, y > H - a.
    """
    c = np.asarray(counts, dtype=float)
    tot = c.sum(axis=-1, keepdims=True)
    if np.any(tot <= 0):
        raise ValueError("nhat_from_counts: empty histogram")
    nb = c.shape[-1]
    return c / tot * nb * nhat_mean_accessible(H, radius)


def bin_centres(H, n_bins, radius=A_RADIUS):
    """Centres of ``n_bins`` equal bins of the accessible region [r, H - r] (r = a by default)."""
    e = np.linspace(*accessible(H, radius), n_bins + 1)
    return 0.5 * (e[1:] + e[:-1])


def delta_dhat(d_mix, err_mix, d_pure, err_pure):
    """Delta d-hat = d-hat(mixture) - d-hat(pure), errors in quadrature."""
    return d_mix - d_pure, float(np.hypot(err_mix, err_pure))


def kernel_profile(centres, H, width: float = 0.25, points: int = 201):
    """A smooth number-density profile of a few centres, for starting the master equation
    where a suspension run starts: Gaussian kernels of ``width`` (units of a), mirrored at the
    wall-contact planes y = a and H - a so that no mass leaves [a, H - a].

    Returns (y (points,), density (points,)) on [1, H - 1]; only its shape is used
    (:func:`hmc.master.transient` rescales it).  Narrow kernels keep d-hat of the start:
    0.25a moved it by < 0.005 for 6 centres, 0.5a by 0.012.
    """
    c = finite_array("centres", centres).ravel()
    if c.size == 0:
        raise ValueError("kernel_profile: no centres")
    if not width > 0:
        raise ValueError(f"kernel_profile: width must be > 0, got {width}")
    lo, hi = accessible(H)
    y = np.linspace(lo, hi, points)
    src = np.concatenate([c, 2 * lo - c, 2 * hi - c])
    return y, np.exp(-0.5 * ((y[:, None] - src[None, :]) / width) ** 2).sum(axis=1)

