"""The error of a suspension's d-hat when its capsules keep their layers: coverage on synthetic
runs with a known slow mode.

Each synthetic capsule's observable is a two-state telegraph process (its layer: ±1, switching at
rate k, mean time 1/(2k) in a state) plus a fast AR(1) noise that all capsules share (the
collective flow, tau 3 samples) and a little noise of its own; the true mean is 0.  The species'
mean series then carries the layer mode at 1/M of its variance, too little for tau_int of the
mean to see, while it dominates the error of the mean.  Over many runs a stated one-sigma
interval must hold the truth about 68 % of the time where the estimator calls it reliable.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import lfilter

from hmc import suspension_runs as sruns
from margio import timeseries as ts


def synthetic_run(rng, n, members=8, rate=0.005, layer=1.0, collective=1.0, own=0.5, tau_fast=3.0):
    flips = rng.random((n, members)) < rate
    states = np.where(np.cumsum(flips, axis=0) % 2 == 0, 1.0, -1.0) * rng.choice([-1.0, 1.0], members)
    r = np.exp(-1.0 / tau_fast)
    e = rng.normal(size=n) * np.sqrt(1 - r * r)
    e[0] = rng.normal()
    common = lfilter([1.0], [1.0, -r], e)
    return layer * states + collective * common[:, None] + own * rng.normal(size=(n, members))


def sampler_rule(mean_series):
    """The sampler's rule on the mean series alone: batches of >= 10 tau_int, reliable with 4."""
    tau = ts.tau_int(mean_series)
    nb, reliable = ts.n_batches_for(mean_series.size, tau)
    mean, err = ts.batch_means(mean_series, nb)
    return mean, err, reliable


def coverage(n, runs, seed):
    rng = np.random.default_rng(seed)
    old = new = 0
    old_claims = new_claims = 0
    for _ in range(runs):
        x = synthetic_run(rng, n)
        m, e, rel = sampler_rule(x.mean(axis=1))
        if rel:
            old_claims += 1
            old += abs(m) <= e
        s = ts.slow_mode_error(x)
        if s["reliable"]:
            new_claims += 1
            new += abs(s["mean"]) <= s["err"]
    return (old / max(old_claims, 1), old_claims), (new / max(new_claims, 1), new_claims)


def test_a_run_as_short_as_the_committed_ones_is_flagged_not_given_a_small_error():
    """600 records with a layer time of 100 (the committed B runs: 300 strain at 0.5 a record,
    layer memory 35-70 strain): the sampler's rule calls most runs reliable (measured 227 of 300)
    and its interval holds the truth in about half of those (0.48); the slow-mode error calls
    none reliable (measured 0)."""
    (old, old_claims), (_, new_claims) = coverage(600, 300, seed=4)
    print(f"sampler's rule: {old_claims} of 300 reliable, coverage {old:.2f}; slow-mode error: {new_claims} reliable")
    assert old_claims >= 0.6 * 300 and old < 0.62
    assert new_claims <= 0.05 * 300


@pytest.mark.slow
def test_a_long_run_is_reliable_and_its_interval_covers_the_truth_68_percent():
    """20000 records (200 layer times): the slow-mode error calls every run reliable and covers
    the truth in 0.62-0.74 of 600 runs (68 % ± 2.5 binomial sigma)."""
    _, (new, claims) = coverage(20000, 600, seed=5)
    print(f"slow-mode error: {claims} of 600 reliable, coverage {new:.3f}")
    assert claims == 600 and 0.62 <= new <= 0.74


def test_the_error_counts_the_blocks_the_run_holds():
    rng = np.random.default_rng(1)
    x = rng.normal(size=(4000, 6))            # white: tau_int ~ 1, 400 blocks of 10 fit
    s = ts.slow_mode_error(x)
    assert s["reliable"] and s["n_blocks"] >= 300 and s["tau"] < 1.5
    assert s["err"] == pytest.approx(1 / np.sqrt(6 * 4000), rel=0.4)
    with pytest.raises(ValueError):
        ts.slow_mode_error(x[:5])


def test_the_b_statistics_carry_the_layer_error():
    """trajectory_statistics of capsules that keep their layers (600 records, layer time 100):
    the error (the slow-mode one) is larger than the sampler's rule (batch means) gives and
    flagged; of capsules that mix at every record (white), it agrees with it and is reliable."""
    H = 10.0
    rng = np.random.default_rng(2)
    sp = np.array([0, 1] * 6)
    x = synthetic_run(rng, 600, members=12)
    y = H / 2 + np.clip(0.25 * H * (0.8 + 0.3 * x), -(H / 2 - 1.1), H / 2 - 1.1) * rng.choice([-1, 1], 12)
    st = sruns.trajectory_statistics(np.arange(600) * 0.5, y, sp, H, burn_in=0.0)
    assert not st["error_reliable"] and np.all(st["dhat_err"] > st["dhat_err_batch"])
    assert all(b < 8 for b in st["layer_blocks"]) and np.all(st["tau_capsule"] > 5)
    white = rng.uniform(1.1, H - 1.1, size=(4000, 12))
    st = sruns.trajectory_statistics(np.arange(4000) * 0.5, white, sp, H, burn_in=0.0)
    assert st["error_reliable"] and np.all(st["tau_capsule"] < 1.0)
    assert st["dhat_err"] == pytest.approx(st["dhat_err_batch"], rel=0.5)


@pytest.mark.parametrize("n,kw", [
    (600, {}),                      # the committed runs' length: the slow-mode error flags them all
    (600, {"rate": 0.0005}),        # layers kept over the whole run
    (2000, {"rate": 0.02}),         # layers changed within a block
    (600, {"collective": 3.0}),     # the shared flow dominates
    (600, {"members": 16}),
])
def test_the_capsules_error_covers_the_truth_where_the_run_is_too_short_for_blocks(n, kw):
    """The members' time means as samples, with the mean series' batch error in quadrature: over
    400 runs the one-sigma interval holds the truth 0.62-0.82 of the time (68 % less 2.5
    binomial sigma; above 68 % where both parts hold the members' changes of layer).  Its scatter
    part alone fails where the shared flow dominates (measured 0.43), the sampler's rule on
    the mean series fails at the committed length (above)."""
    rng = np.random.default_rng(7)
    hits = 0
    for _ in range(400):
        x = synthetic_run(rng, n, **kw)
        hits += abs(x.mean()) <= ts.member_error(x)
    print(f"{n} records {kw}: coverage {hits / 400:.3f}")
    assert 0.62 <= hits / 400 <= 0.82


def test_the_capsules_error_of_one_member_is_its_series_error():
    rng = np.random.default_rng(2)
    x = rng.normal(size=(4000, 1))
    s = ts.member_error(x)
    assert s == pytest.approx(1 / np.sqrt(4000), rel=0.3)
    with pytest.raises(ValueError, match="T >= 8"):
        ts.member_error(x[:5])
