"""HMC sampler: exact rates, exponential waiting times, exact migration, seeds."""

import numpy as np
import pytest
from scipy import stats
from scipy.integrate import solve_ivp

from hmc import _kernels as K
from hmc import observables as obs
from hmc import sampler
from hmc import synthetic as syn
from hmc import tables as tb
from hmc.model import suspension

H = 2 / 0.197


def _fixed_config_run(model, N, n0, T, seed, cap=0):
    packed = sampler.pack_model(model)
    ns = packed[0]
    rng = np.random.default_rng(seed)
    y = rng.uniform(1, H - 1, N)
    sp = rng.integers(0, ns, N).astype(np.int64)
    L = N / (n0 * H)
    d = np.abs(y[:, None] - y[None, :])[np.triu_indices(N, 1)]
    nu = (d * (d <= 2.5)).sum() / L  # footnote nu = sum over pairs |delta|/L
    yy = y.copy()
    _, _, c, times = K.simulate(yy, sp, *packed, H, L, 50, T / 50, 10, 1,
                                np.uint64(seed + 1000), False, False, cap)
    np.testing.assert_array_equal(yy, y)  # displacements and migration off: configuration fixed
    return nu, c, times


@pytest.mark.parametrize("seed,N", [(1, 30), (2, 100)])
def test_collision_rate_matches_sum_of_pair_rates(syn_tables, seed, N):
    m = suspension(syn_tables, 0.5, 0.23)
    T = 3e3
    nu, c, _ = _fixed_config_run(m, N, 0.093, T, seed)
    expected = nu * T
    assert abs(c[K.C_ACCEPTED] - expected) < 3 * np.sqrt(expected)
    # candidates arrive at the majorant rate N(N-1)/2 delta_cut/L
    lam = 0.5 * N * (N - 1) * 2.5 / (N / (0.093 * H))
    assert abs(c[K.C_CANDIDATES] - lam * T) < 3 * np.sqrt(lam * T)


def test_waiting_times_exponential(syn_tables):
    m = suspension(syn_tables, 0.5, 0.23)
    nu, c, times = _fixed_config_run(m, 40, 0.093, 2e3, 3, cap=20000)
    w = np.diff(np.concatenate([[0.0], times]))
    assert w.size > 5000
    p = stats.kstest(w, "expon", args=(0, 1 / nu)).pvalue
    assert p > 1e-3
    # and not exponential with a 3 % wrong rate (the test has power)
    assert stats.kstest(w, "expon", args=(0, 1 / (1.03 * nu))).pvalue < p


def test_pure_migration_follows_ode(syn_tables):
    m = suspension(syn_tables, 0.5, 0.23)
    y0 = np.linspace(1.05, H - 1.05, 20)
    raw = sampler.replica(m, 0.026, 20, 400.0, 5, obs_every=5.0, displace=False, y0=y0)
    for q in range(20):
        sp = m.species[raw["sp"][q]]
        v = m.velocity[sp]
        sol = solve_ivp(lambda _, z: v(z), (0, 400.0), [y0[q]], method="DOP853", rtol=1e-12, atol=1e-13,
                        max_step=0.5)
        assert abs(raw["y"][q] - sol.y[0, -1]) < 1e-6


def test_same_seed_identical_different_seeds_consistent(syn_tables):
    m = suspension(syn_tables, 0.5, 0.23)
    kw = dict(n_particles=100, strain=3e4, obs_every=5.0)
    a = sampler.run(m, 0.026, seed=11, **kw)
    b = sampler.run(m, 0.026, seed=11, **kw)
    for k in ("dhat", "dhat_err", "nhat", "collisions", "candidates", "wall_events", "burn_in"):
        assert a[k] == b[k]
    c = sampler.run(m, 0.026, seed=12, **kw)
    assert c["collisions"] != a["collisions"]
    for s in m.species:
        z = (a["dhat"][s] - c["dhat"][s]) / np.hypot(a["dhat_err"][s], c["dhat_err"][s])
        assert abs(z) < 3


def test_replicas_threads_reproducible(syn_tables):
    m = suspension(syn_tables, 0.9, 0.23)
    kw = dict(n_particles=50, strain=1e4, obs_every=5.0, replicas=2, seed=3)
    a = sampler.run(m, 0.026, threads=1, **kw)
    b = sampler.run(m, 0.026, threads=2, **kw)
    assert a["dhat"] == b["dhat"] and a["dhat_replicas"] == b["dhat_replicas"]
    assert len(a["dhat_replicas"]["s"]) == 2


def test_result_fields_and_counts(syn_tables):
    m = suspension(syn_tables, 0.5, 0.23)
    r = sampler.run(m, 0.026, 100, strain=1e4, seed=1, obs_every=5.0)
    assert r["numbers"] == {"s": 50, "f": 50}
    assert r["rejected"] + r["collisions"] == r["candidates"]
    assert set(r["wall_events"]) == {"collision", "migration", "total"}
    assert len(r["nhat"]["y"]) == 40 and len(r["nhat"]["s"]) == 40
    # n-hat = n / n0^s (n0^s over the whole slit): mean H/(H - 2) over the accessible bins, 1 over [0, H]
    assert np.mean(r["nhat"]["s"]) == pytest.approx(H / (H - 2.0))
    assert np.sum(r["nhat"]["s"]) * (H - 2.0) / 40 / H == pytest.approx(1.0)
    assert 0 <= r["burn_in"]["max_fraction"] <= 0.5


@pytest.mark.parametrize("xf", [0.0, 0.5])
def test_nhat_of_uniform_frozen_configuration(syn_tables, xf):
    """Through the sampler: centres frozen (no migration, no displacement) on a uniform
    grid over [a, H - a], 4 per bin, give n-hat = H/(H - 2a) = 1.2453 in every bin (pure
    suspension), and X_s n-hat_s + X_f n-hat_f does in a mixture; each species' n-hat integrates
    to 1 over the whole slit [0, H]."""
    m = suspension(syn_tables, xf, 0.23)
    bins = 20
    y0 = np.repeat(obs.bin_centres(H, bins), 4)
    raw = sampler.replica(m, 0.026, y0.size, 400.0, 5, obs_every=2.0, n_bins=bins, migrate=False,
                          displace=False, y0=y0)
    np.testing.assert_array_equal(raw["y"], y0)
    st = sampler._stationary(raw, symmetrize=False)
    x = np.array([raw["numbers"][a] / y0.size for a in m.species])
    np.testing.assert_allclose(x @ st["nhat"], H / (H - 2.0), rtol=1e-12)
    for q in range(len(m.species)):
        assert st["nhat"][q].sum() * (H - 2.0) / bins / H == pytest.approx(1.0)


def test_wall_rule_mirrors_and_counts(tmp_path):
    # huge displacements force wall crossings: they are mirrored and counted
    d = syn.synthetic_tables(tmp_path, coef={"ss": 3.0, "ff": 3.0, "sf": 3.0, "fs": 3.0})
    m = suspension(tb.load_tables(d, 0.197), 0.5, 0.23)
    r = sampler.run(m, 0.093, 60, strain=2e3, seed=2, obs_every=5.0)
    assert r["wall_events"]["collision"] > 0
    raw = sampler.replica(m, 0.093, 60, 2e3, 2, obs_every=5.0)
    assert raw["y"].min() >= 1.0 and raw["y"].max() <= H - 1.0


@pytest.mark.parametrize("kw", [dict(n0=0.0), dict(n0=-1.0), dict(n_particles=1), dict(strain=-5.0)])
def test_bad_input_raises(syn_tables, kw):
    m = suspension(syn_tables, 0.5, 0.23)
    args = dict(n0=0.026, n_particles=100, strain=1e3)
    args.update(kw)
    with pytest.raises(ValueError):
        sampler.run(m, **args)


def test_progress_reports_the_share_done_in_order_up_to_all(syn_tables):
    """Threaded replicas report their chunks through one ``progress``: shares that never go back,
    the last one 1; the printed line says the share, the strain, the replicas and the times."""
    from hmc import sampler

    m = suspension(syn_tables, 0.5, 0.23)
    seen = []
    r = sampler.run(m, 0.026, 40, strain=2e5, seed=2, replicas=2, threads=2, obs_every=5.0,
                    progress=lambda f, el: seen.append((f, el)))
    shares = [f for f, _ in seen]
    assert len(seen) >= 4 and shares == sorted(shares) and shares[-1] == 1.0
    assert all(0 < f <= 1 for f in shares) and r["error_reliable"] in (True, False)
    lines = []
    line = sampler.ProgressLine(lines.append, "python -m hmc run", 2e5, 2, interval=0.0)
    for f, el in seen:
        line(f, el)
    assert lines[-1].startswith("python -m hmc run: 100 % of 200000 strain x 2 replicas, elapsed")
    assert "remaining ~" in lines[0] and "remaining" not in lines[-1]
    quiet = []
    sampler.ProgressLine(quiet.append, "x", 1.0, 1, interval=60.0)(1.0, 0.5)
    assert quiet == []                       # a short run prints no line at all
