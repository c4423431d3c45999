"""Burn-in detection, batch means, replica combination, normalisations."""

import numpy as np
import pytest

from hmc import observables as obs
from hmc import suspension_runs as sruns
from margio import timeseries as ts


def _ar1(n, phi, rng, sigma=1.0):
    e = rng.normal(0, sigma, n)
    x = np.empty(n)
    x[0] = e[0] / np.sqrt(1 - phi**2)
    for i in range(1, n):
        x[i] = phi * x[i - 1] + e[i]
    return x


def test_mser_finds_transient():
    rng = np.random.default_rng(0)
    n = 20000
    x = _ar1(n, 0.5, rng, 0.1) + 2.0 * np.exp(-np.arange(n) / 500.0)
    d = ts.mser(x)
    assert 1000 < d < 6000  # the transient (2 exp(-t/500)) is below the noise after ~ 3000
    assert ts.mser(_ar1(n, 0.5, rng, 0.1)) < 2000


def test_batch_means_error_matches_theory():
    rng = np.random.default_rng(1)
    phi, n = 0.9, 200000
    errs, means = [], []
    for _ in range(20):
        x = _ar1(n, phi, rng)
        m, e = ts.batch_means(x)
        means.append(m)
        errs.append(e)
    # exact standard error of the mean of AR(1): sigma_x sqrt((1+phi)/(1-phi) / n)
    exact = np.sqrt(1 / (1 - phi**2)) * np.sqrt((1 + phi) / (1 - phi) / n)
    assert np.mean(errs) == pytest.approx(exact, rel=0.1)
    assert np.std(means) == pytest.approx(exact, rel=0.4)


def test_combine_replicas():
    m, e = ts.combine(np.array([1.0, 2.0]), np.array([0.1, 0.1]))
    assert m == 1.5 and e == pytest.approx(0.1 / np.sqrt(2))
    m, e = ts.combine(np.array([1.0, 4.0]), np.array([0.1, 0.2]), weights=[3, 1])
    assert m == pytest.approx(1.75) and e == pytest.approx(np.sqrt((0.75 * 0.1) ** 2 + (0.25 * 0.2) ** 2))
    with pytest.raises(FloatingPointError):
        ts.combine(np.array([1.0, np.nan]), np.array([0.1, 0.1]))


def test_nhat_and_dhat_normalisation():
    H = 10.0
    c = np.array([[1, 2, 3, 4]])
    nh = obs.nhat_from_counts(c, H)
    # n-hat = n / n0 with n0 the mean over the whole slit [0, H]: mean 1 over [0, H]
    # (zero in the excluded layers of width a = 1), H/(H - 2) over the accessible bins
    w = (H - 2.0) / c.shape[-1]
    assert (nh * w).sum() / H == pytest.approx(1.0)
    assert nh.mean() == pytest.approx(H / (H - 2.0))
    np.testing.assert_allclose(nh[0] / nh[0, 0], [1, 2, 3, 4])
    d = obs.dhat_from_dsum(np.array([[8.0]]), [4.0], H)  # mean |y - H/2| = 2
    assert d[0, 0] == pytest.approx(0.4)
    assert obs.delta_dhat(0.5, 0.003, 0.45, 0.004) == (pytest.approx(0.05), pytest.approx(0.005))


@pytest.mark.parametrize("confinement", [0.197, 0.5])
def test_nhat_of_uniform_accessible_distribution_is_H_over_H_minus_2a(confinement):
    """A distribution uniform over a <= y <= H - a has n-hat = H/(H - 2a) in every bin
    (1.2453 at the paper's 2a/H = 0.197), not 1."""
    H = 2.0 / confinement
    rng = np.random.default_rng(4)
    counts = np.full((3, 2, 40), 250)  # (blocks, species, bins) of equal counts
    nh = obs.nhat_from_counts(counts, H)
    np.testing.assert_allclose(nh, H / (H - 2.0), rtol=1e-12)
    assert obs.nhat_mean_accessible(H) == pytest.approx(1.0 / (1.0 - confinement))
    # a large uniform sample: every bin within its Poisson error of H/(H - 2)
    y = rng.uniform(1.0, H - 1.0, 400000)
    c, _ = np.histogram(y, bins=np.linspace(1.0, H - 1.0, 41))
    nh = obs.nhat_from_counts(c, H)
    assert np.all(np.abs(nh / (H / (H - 2.0)) - 1.0) < 5.0 / np.sqrt(c))
    with pytest.raises(ValueError):
        obs.nhat_mean_accessible(2.0)


def test_combine_error_never_below_replica_scatter():
    rng = np.random.default_rng(3)
    # replicas scattered with sd 1 but claiming errors of 0.3: the scatter wins
    means = rng.normal(0.0, 1.0, 8)
    m, e = ts.combine(means, np.full(8, 0.3))
    assert e == pytest.approx(np.sqrt(8 / 7 * np.sum((means - means.mean()) ** 2) / 64))
    assert e > np.sqrt(8) * 0.3 / 8
    # honest errors larger than the scatter are kept
    m, e = ts.combine(np.array([1.0, 1.01, 0.99, 1.0]), np.full(4, 0.2))
    assert e == pytest.approx(0.1)
    # fewer than 4 replicas: the propagated errors only
    m, e = ts.combine(np.array([0.0, 10.0, 5.0]), np.full(3, 0.3))
    assert e == pytest.approx(np.sqrt(3) * 0.3 / 3)
    # arrays of bins combine element-wise
    m, e = ts.combine(np.array([[0.0, 1.0]] * 2 + [[2.0, 1.0]] * 2), np.full((4, 2), 0.01))
    assert e[0] > 0.5 and e[1] == pytest.approx(0.005)


def _fake_series(rng, T, n, H, every=0.5):
    t = every * np.arange(T)
    species = np.arange(n) % 2
    return t, rng.uniform(1.0, H - 1.0, size=(T, n)), species


def test_seed_dhat_series_averages_the_seeds_on_their_common_records():
    H = 2 / 0.197
    rng = np.random.default_rng(3)
    runs = [_fake_series(rng, T, 6, H) for T in (12, 10, 11)]
    t, kinds, mean, err = sruns.seed_dhat_series(runs, H)
    assert t.size == 10 and list(kinds) == [0, 1]
    per = np.array([[[np.mean(np.abs(y[j, sp == k] - H / 2)) * 2 / H for k in (0, 1)]
                     for j in range(10)] for _, y, sp in runs])
    assert np.allclose(mean, per.mean(axis=0), rtol=0, atol=1e-14)
    assert np.allclose(err, per.std(axis=0, ddof=1) / np.sqrt(3), rtol=0, atol=1e-14)
    assert sruns.seed_dhat_series(runs[:1], H)[3] is None
    shifted = (runs[1][0] + 0.25, *runs[1][1:])
    with pytest.raises(ValueError, match="different strains"):
        sruns.seed_dhat_series([runs[0], shifted], H)
    pure = (runs[1][0], runs[1][1], np.zeros(6, int))
    with pytest.raises(ValueError, match="different species"):
        sruns.seed_dhat_series([runs[0], pure], H)


def test_start_profile_is_the_kernel_density_of_every_seeds_first_record():
    H = 2 / 0.197
    rng = np.random.default_rng(4)
    runs = [_fake_series(rng, 5, 6, H) for _ in range(2)]
    prof = sruns.start_profile(runs, H, 0.25)
    assert sorted(prof) == ["f", "s"]
    for k, a in ((0, "s"), (1, "f")):
        first = np.concatenate([y[0, sp == k] for _, y, sp in runs])
        y, dens = obs.kernel_profile(first, H, 0.25)
        assert np.array_equal(prof[a][0], y) and np.array_equal(prof[a][1], dens)
    # later records do not enter
    moved = [(t, np.vstack([y[:1], y[1:] + 0.3]), sp) for t, y, sp in runs]
    assert np.array_equal(sruns.start_profile(moved, H)["s"][1], prof["s"][1])


def test_wall_gaps_are_each_capsules_gap_less_its_own_radius():
    """Two records of 10 capsules in H = 10: nine unit capsules at heights 2..6 and 4..8 and one of
    radius 0.5 at the wall-nearest height; the smallest gap is each wall's nearest capsule less
    its own radius, the quantile is over each capsule's nearer wall."""
    H = 10.0
    sp = np.array([0] * 9 + [1])
    y = np.array([np.r_[np.linspace(2, 6, 9), 0.7], np.r_[np.linspace(4, 8, 9), 9.2]])
    g = obs.wall_gaps(y, sp, H, [1.0, 0.5])
    # record 0: lower wall 0.7 - 0.5 = 0.2, upper H - 6 - 1 = 3; record 1: 4 - 1 = 3, 10 - 9.2 - 0.5 = 0.3
    assert g["min"] == pytest.approx([0.5 * (0.2 + 3.0), 0.5 * (3.0 + 0.3)])
    near = np.minimum(y - np.r_[np.ones(9), 0.5], H - y - np.r_[np.ones(9), 0.5])
    assert g["q"] == pytest.approx(np.quantile(near, obs.WALL_QUANTILE, axis=1))
    # with one radius for all, the small capsule's gap would be 0.5 less
    assert obs.wall_gaps(y, sp, H, [1.0, 1.0])["min"][0] == pytest.approx(0.5 * (-0.3 + 3.0))


def test_dhat_by_wall_splits_each_species_by_half():
    """Capsules at known heights in H = 10: each half's d-hat per species is its own capsules'
    2 mean|y - 5| / 10; a half without a species is NaN; both halves weighted by their counts
    give the whole slit's d-hat."""
    H = 10.0
    sp = np.array([0, 0, 1, 1, 0])
    y = np.array([[1.0, 8.0, 4.0, 6.5, 3.0],      # lower: stiff 1, 3; floppy 4. upper: stiff 8; floppy 6.5
                  [6.0, 7.0, 9.0, 8.0, 5.5]])     # every capsule in the upper half
    kinds, d = obs.dhat_by_wall(y, sp, H)
    assert list(kinds) == [0, 1] and d.shape == (2, 2, 2)
    assert d[0, 0] == pytest.approx([2 * (4 + 2) / 2 / H, 2 * 1 / H])
    assert d[0, 1] == pytest.approx([2 * 3 / H, 2 * 1.5 / H])
    assert np.isnan(d[1, 0]).all() and d[1, 1] == pytest.approx([2 * (1 + 2 + 0.5) / 3 / H, 2 * (4 + 3) / 2 / H])
    whole = obs.dhat_series(y, sp, H)[1]
    lower_s = np.array([2, 0])
    assert whole[0, 0] == pytest.approx((lower_s[0] * d[0, 0, 0] + 1 * d[0, 1, 0]) / 3)
