"""Each numba kernel against its plain-NumPy reference and against scipy."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hmc import _kernels as K
from hmc import master, sampler
from hmc import tables as tb
from hmc.model import suspension

H = 2 / 0.197


def _curve_with_zero():
    # a velocity with an interior stable zero and an unstable one, pointing at
    # the upper wall near it: exercises approach to zeros and the wall stop
    x = np.array([1.0, 2.0, 3.5, 5.0, 6.0, 7.5, H - 1])
    v = np.array([0.08, 0.03, 0.0, -0.02, 0.0, 0.04, 0.09])
    return x, v


@pytest.mark.parametrize("which", ["synthetic", "zeros"])
def test_flow_matches_ode_and_reference(syn_tables, which):
    if which == "synthetic":
        c = suspension(syn_tables, 0.5, 0.23).velocity["f"]
        x, v = c.x, c.v
    else:
        x, v = _curve_with_zero()
    rng = np.random.default_rng(1)
    y0 = rng.uniform(1.0, H - 1.0, 25)
    for t in (0.3, 7.0, 150.0):
        got = np.array([K.flow(x, v, x.size, y, t)[0] for y in y0])
        ref, _ = K.flow_ref(x, v, y0, t)
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
        for y, g in zip(y0, got):
            # the interpolant has kinks: integrate with tight tolerances, no events
            sol = solve_ivp(lambda _, z: np.interp(z, x, v), (0, t), [y], method="DOP853", rtol=1e-12,
                            atol=1e-13, max_step=0.05)
            yode = min(max(sol.y[0, -1], 1.0), H - 1)
            assert abs(g - yode) < 1e-6


def test_flow_wall_stop_counted():
    x, v = _curve_with_zero()
    y, hit = K.flow(x, v, x.size, 8.9, 1e4)
    assert y == H - 1 and hit == 1
    y2, hit2 = K.flow(x, v, x.size, y, 10.0)
    assert y2 == H - 1 and hit2 == 0
    yz, _ = K.flow(x, v, x.size, 4.0, 1e5)  # converges to the stable zero, never crosses
    assert abs(yz - 3.5) < 1e-9


def test_flow_composition_exact(syn_tables):
    c = syn_tables.migration["f"]
    y = 1.3
    a, _ = K.flow(c.x, c.v, c.x.size, y, 40.0)
    b = y
    for _ in range(40):
        b, _ = K.flow(c.x, c.v, c.x.size, b, 1.0)
    assert abs(a - b) < 1e-12


def test_wall_factor_one_definition_kernel_equals_numpy():
    """eta = 1 - exp(-(d_w - a)): the compiled copy in the kernel equals the NumPy one to 1 ulp
    (numba's scalar exp and NumPy's vectorised exp may round differently)."""
    rng = np.random.default_rng(3)
    y = np.concatenate([[1.0, 1.5, 2.0, H / 2, H - 1.5, H - 1.0], rng.uniform(1.0, H - 1.0, 200)])
    ref = K.wall_factor(y, H)
    dw = np.minimum(y, H - y)
    np.testing.assert_array_equal(ref, 1 - np.exp(-(dw - 1)))  # the formula of the paper
    got = np.array([K.wall_factor_jit(v, H) for v in y])
    np.testing.assert_array_max_ulp(got, ref, maxulp=1)
    assert K.wall_factor_jit(1.0, H) == 0.0 and K.wall_factor(H - 1.0, H) == 0.0
    assert K.wall_factor_jit(H - 1.5, H) == pytest.approx(1 - np.exp(-0.5), rel=1e-12)
    # the master equation damps with the same function (no copy of its own)
    assert master.wall_factor is K.wall_factor
    assert tb.accessible(H) == (1.0, H - 1.0)
    # a capsule of radius r is damped over its own size: zero at its contact d_w = r
    for r in (0.5, 1.5):
        assert K.wall_factor_jit(r, H, r) == 0.0 and K.wall_factor(H - r, H, r) == 0.0
        assert K.wall_factor_jit(1.5 * r, H, r) == pytest.approx(1 - np.exp(-0.5), rel=1e-12)


def test_splitmix_reference_stream():
    r = K.SplitMixRef(123)
    st = np.uint64(123)
    for _ in range(50):
        st, u = K.uniform(np.uint64(st))  # uint64 comes back as a Python int
        assert u == r.random()
    for n in (2, 7, 100, 401):
        st, i, j = K.pair(np.uint64(st), n)
        assert (i, j) == r.pair(n) and i != j and 0 <= i < n and 0 <= j < n


def test_ziggurat_exponential_stream_and_distribution():
    from scipy import stats

    r = K.SplitMixRef(7)
    ke, we, fe = K.zig_tables()
    st = np.uint64(7)
    draws = np.empty(200_000)
    for k in range(draws.size):
        st, draws[k] = K.exponential(np.uint64(st), ke, we, fe)
        if k < 3000:  # covers the slow paths (~1 % of draws) many times
            assert draws[k] == r.exponential()
    assert stats.kstest(draws, "expon").pvalue > 1e-3
    assert abs(draws.mean() - 1.0) < 5 * 1.0 / np.sqrt(draws.size)
    # the tail beyond the last layer (p = exp(-7.7) = 4.5e-4) is reached and is exponential too
    tail = draws[draws > K.ZIG_R] - K.ZIG_R
    assert tail.size > 30 and stats.kstest(tail, "expon").pvalue > 1e-3


def _kernel_inputs(syn_tables, seed, N):
    """The packed X_f 0.5 model, N random heights and species, the rng that drew them and L at n0 0.093."""
    packed = sampler.pack_model(suspension(syn_tables, 0.5, 0.23))
    rng = np.random.default_rng(seed)
    y0 = rng.uniform(1, H - 1, N)
    sp = rng.integers(0, 2, N).astype(np.int64)
    return packed, y0, sp, rng, N / (0.093 * H)


@pytest.mark.parametrize("migrate", [True, False])
def test_simulate_matches_eager_reference(syn_tables, migrate):
    packed, y0, sp, _, L = _kernel_inputs(syn_tables, 0, 16)
    ns, vx, vv, vn, dx, dv, dn, rad, cut, sig = packed
    assert list(cut) == [2.5] * 4 and list(sig) == [1.0] * 4 and list(rad) == [1.0, 1.0]
    c = kernel_equals_reference(packed, y0, sp, H, L, 60, 99, migrate)
    assert c[K.C_ACCEPTED] > 50


def kernel_equals_reference(packed, y0, sp, H, L, n_obs, seed, migrate):
    """Run the kernel and its eager reference from ``y0`` for ``n_obs`` unit observations; assert
    equal counters, positions, series and histograms; return the kernel's counters."""
    ns, vx, vv, vn, dx, dv, dn, rad, cut, sig = packed
    y = y0.copy()
    ds, hist, c, _ = K.simulate(y, sp, *packed, H, L, n_obs, 1.0, 10, 4, np.uint64(seed), migrate, True, 0)
    vc = [(vx[a, : vn[a]], vv[a, : vn[a]]) for a in range(ns)]
    dc = [(dx[p, : dn[p]], dv[p, : dn[p]]) for p in range(ns * ns)]
    ds2, hist2, c2, y2 = K.simulate_ref(y0, sp, ns, vc, dc, rad, cut, sig, H, L, n_obs, 1.0, 10, 4, seed,
                                        migrate=migrate)
    for q in (K.C_CANDIDATES, K.C_ACCEPTED, K.C_WALL_COLLISION, K.C_WALL_MIGRATION, K.C_OBS):
        assert c[q] == c2[q]
    np.testing.assert_allclose(y, y2, atol=1e-11)
    np.testing.assert_allclose(ds, ds2, atol=1e-10)
    np.testing.assert_array_equal(hist, hist2)
    return c


@pytest.mark.parametrize("migrate", [True, False])
def test_simulation_in_chunks_is_the_one_call_run_bit_for_bit(syn_tables, migrate):
    """The resumable kernel (Ctrl-C falls between its chunks): any split into chunks, including
    chunks of one observation and chunks that end while observations are still due before the
    pending candidate, gives the one-call run's positions, series, histograms and counters."""
    packed, y0, sp, rng, L = _kernel_inputs(syn_tables, 4, 40)
    n_obs = 3000
    args = (sp, *packed, H, L, n_obs, 0.005, 10, 7, np.uint64(5), migrate, True, 50)
    y1 = y0.copy()
    ds, hist, c, times = K.simulate(y1, *args)
    sim = K.Simulation(y0.copy(), *args)
    stops = np.cumsum(rng.integers(1, 40, n_obs))
    for stop in [1, 2, 3] + [int(x) + 3 for x in stops if x + 3 < n_obs]:
        sim.advance(stop)
        assert sim.observations == stop
    sim.advance(10**9)  # past the end: stops at n_obs
    assert sim.observations == n_obs
    # fewer candidates than observations: most chunks ended with observations still due before
    # the pending candidate
    assert c[K.C_CANDIDATES] < n_obs and c[K.C_ACCEPTED] > 20
    np.testing.assert_array_equal(sim.y, y1)
    np.testing.assert_array_equal(sim.dsum, ds)
    np.testing.assert_array_equal(sim.hist, hist)
    np.testing.assert_array_equal(sim.counts, c)
    np.testing.assert_array_equal(sim.times, times)


def test_collision_assemble_matches_reference(syn_tables):
    m = suspension(syn_tables, 0.4, 0.23)
    op = master.build_operator(m, 24)
    rng = np.random.default_rng(2)
    M = op.M
    N = rng.uniform(0.5, 1.5, 2 * M)
    for qa, qb, kk, ll, w, t0, f in op.pairs:
        F = np.zeros(2 * M)
        J = np.zeros((2 * M, 2 * M))
        K.collision_assemble(N[qa * M:(qa + 1) * M], N[qb * M:(qb + 1) * M], 0.9, kk, ll, w, t0, f, F, J, qa * M,
                             qb * M, True)
        F2, J2 = K.collision_assemble_ref(N[qa * M:(qa + 1) * M], N[qb * M:(qb + 1) * M], 0.9, kk, ll, w, t0, f,
                                          2 * M, qa * M, qb * M)
        np.testing.assert_allclose(F, F2, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(J, J2, rtol=1e-12, atol=1e-15)
