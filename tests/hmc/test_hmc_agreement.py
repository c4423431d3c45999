"""HMC sampler against the deterministic master equation (the oracle).

Synthetic tables (conftest): v_m = A (1/y^2 - 1/(H-y)^2), A_s = 0.02,
A_f = 0.05; Delta^{ab} = c_ab (1 - (delta/2.5)^2)^2.  n0 = 0.026, xi = 0.23.

The master equation is the N_p -> infinity (mean-field, molecular-chaos) limit
of the N_p-particle HMC process.  At finite N_p the HMC carries an O(1/N_p)
bias from pair correlations and density fluctuations (measured: d-hat_f about
0.1/N_p low, i.e. 1e-3 at N_p = 100, 2.5e-4 at N_p = 400), which long runs
resolve.  The test therefore compares the oracle with the HMC extrapolated
linearly in 1/N_p through N_p = 100 and 400, f_inf = (4 f_400 - f_100)/3, with
its propagated error, for d-hat and every n-hat bin; the oracle is the
Richardson-extrapolated master equation (grid error far below the statistical
one).  All runs are long enough (>= 40 tau_int) for the batch-means errors to
be trusted (``error_reliable``); at N_p = 1600 the raw HMC meets the oracle to
3e-5 (``test_large_np_converges_to_master``).  The raw fixed-N_p comparison is printed by
``python -m benchmarks hmc agreement``.
"""

import numpy as np
import pytest

from hmc import master, sampler
from hmc.model import suspension

N0, XI, BINS, CELLS = 0.026, 0.23, 40, 320


def extrapolated_hmc(model, seed, strain=(1e5, 1e5)):
    runs = {}
    for n, s in zip((100, 400), strain):
        runs[n] = sampler.run(model, N0, n, strain=s, seed=seed + n, replicas=2, threads=2, obs_every=5.0,
                              n_bins=BINS)
        assert runs[n]["error_reliable"], (n, runs[n]["tau_int_strain"])
    out = {"dhat": {}, "dhat_err": {}, "nhat": {}, "nhat_err": {}}
    for a in model.species:
        d1, e1 = runs[100]["dhat"][a], runs[100]["dhat_err"][a]
        d4, e4 = runs[400]["dhat"][a], runs[400]["dhat_err"][a]
        out["dhat"][a] = (4 * d4 - d1) / 3
        out["dhat_err"][a] = np.hypot(4 * e4, e1) / 3
        n1, m1 = np.array(runs[100]["nhat"][a]), np.array(runs[100]["nhat"][a + "_err"])
        n4, m4 = np.array(runs[400]["nhat"][a]), np.array(runs[400]["nhat"][a + "_err"])
        out["nhat"][a] = (4 * n4 - n1) / 3
        out["nhat_err"][a] = np.hypot(4 * m4, m1) / 3
    return out, runs


def check(model, seed, strain=(1e5, 1e5), cells=CELLS):
    me = master.extrapolated(model, N0, cells, BINS)
    h, runs = extrapolated_hmc(model, seed, strain)
    for a in model.species:
        z = (h["dhat"][a] - me["dhat"][a]) / h["dhat_err"][a]
        assert abs(z) < 3, (a, h["dhat"][a], h["dhat_err"][a], me["dhat"][a])
        # even the un-extrapolated fine grid is within one statistical error
        assert me["dhat_grid_err"][a] < h["dhat_err"][a]
        err = h["nhat_err"][a]
        diff = h["nhat"][a] - me["nhat"][a]
        # batch-means errors need many counts per batch: in (nearly) empty bins
        # next to the walls (n-hat < 0.02) only require the oracle to be as empty
        seen = (err > 0) & (np.maximum(h["nhat"][a], me["nhat"][a]) >= 0.02)
        assert np.all(np.abs(diff[~seen]) < 0.02), (a, diff[~seen])
        zn = np.abs(diff[seen] / err[seen])
        # each bin within 3 errors, allowing for ~36 bins per profile and for
        # errors estimated from few batches: at most 2 bins in (3, 4) sigma
        assert zn.max() < 4 and np.sum(zn > 3) <= 2, (a, np.round(diff[seen] / err[seen], 1))
        # no chi^2 over bins: the bins are strongly correlated (the slowest
        # mode moves mass between the wall peaks and the centre coherently), so
        # sum z^2 is not chi^2-distributed; d-hat tests that mode directly
    return h, me, runs


def test_hmc_matches_master_fast(syn_tables):
    # 2e5 strain: the estimated tau_int of 1e5-strain replicas ranges over 650-3600
    # strain (16 replicas), so 1e5 would leave < 40 tau_int in some of them; the
    # smaller statistical error then needs the finer master grid
    check(suspension(syn_tables, 0.5, XI, "A"), seed=21, strain=(2e5, 2e5), cells=640)


@pytest.mark.slow
@pytest.mark.parametrize("case", ["A", "B", "C"])
@pytest.mark.parametrize("xf", [0.1, 0.5, 0.9])
def test_hmc_matches_master(syn_tables, xf, case):
    check(suspension(syn_tables, xf, XI, case), seed=int(1000 * xf) + ord(case), strain=(2.5e5, 1.5e5))


@pytest.mark.slow
def test_finite_np_bias_shrinks(syn_tables):
    """The raw N_p = 400 floppy d-hat is closer to the oracle than N_p = 100 (1/N_p trend)."""
    model = suspension(syn_tables, 0.9, XI, "A")
    me = master.extrapolated(model, N0, CELLS, BINS)
    runs = {n: sampler.run(model, N0, n, strain=s, seed=7, replicas=4, threads=2, obs_every=10.0)
            for n, s in ((100, 2e5), (400, 1e5))}
    b1 = runs[100]["dhat"]["f"] - me["dhat"]["f"]
    b4 = runs[400]["dhat"]["f"] - me["dhat"]["f"]
    e1, e4 = runs[100]["dhat_err"]["f"], runs[400]["dhat_err"]["f"]
    assert abs(b4) < abs(b1)
    assert abs(b1) > 3 * e1  # the finite-N bias is resolved at N_p = 100 ...
    assert abs(b4 - b1 / 4) < 3 * np.hypot(e4, e1 / 4)  # ... and scales like 1/N_p


@pytest.mark.slow
def test_large_np_converges_to_master(syn_tables):
    """Pure stiff suspension at N_p = 1600: the 1/N_p bias (~ -0.1/N_p, i.e. ~ -6e-5 here,
    2 errors of this run) is small, and the HMC extrapolated in 1/N_p through N_p = 400 and
    1600 meets the master equation within 3 errors (measured raw biases: -1.1e-3, -2.5e-4
    at N_p = 100, 400; at 1600 -1e-5 and -1.5e-4 with two random streams, +-3e-5)."""
    model = suspension(syn_tables, 0.0, XI, "A")
    me = master.extrapolated(model, N0, 512, BINS)["dhat"]["s"]
    h = {n: sampler.run(model, N0, n, strain=s, seed=1234 + n, replicas=2, threads=2, obs_every=5.0)
         for n, s in ((400, 2e5), (1600, 1e5))}
    assert h[1600]["error_reliable"] and h[1600]["dhat_err"]["s"] < 5e-5
    assert abs(h[1600]["dhat"]["s"] - me) < 3e-4          # raw: already within 3e-4
    ext = (4 * h[1600]["dhat"]["s"] - h[400]["dhat"]["s"]) / 3
    err = np.hypot(4 * h[1600]["dhat_err"]["s"], h[400]["dhat_err"]["s"]) / 3
    assert abs(ext - me) < 3 * err, (h[400]["dhat"]["s"], h[1600]["dhat"]["s"], me, err)


@pytest.mark.slow
@pytest.mark.parametrize("xf,tracer", [(0.01, "f"), (0.99, "s")])
def test_single_particle_species_matches_master(syn_tables, xf, tracer):
    """The dilute points of fig3: at N_p = 100 the minority species is one particle.

    Its d-hat is a time average of that one particle, whose tau_int the batch-means
    estimate misses (8 replicas of 5e5 strain at X_f = 0.99 scattered 1.65x more than
    their errors; with the fast preset's BI tables at phi_v = 0.12 and 4 x 2e4 strain,
    12 seeds gave rms z = 2.3), so the combined error is floored by the replica scatter
    (margio.timeseries.combine) and the test uses 8 replicas.  Like every species it
    carries the O(1/N_p) bias (one N_p = 100 run: -0.0053, 3.4 errors, at X_f = 0.01), so it is
    compared after the same 1/N_p extrapolation, through N_p = 100 (one tracer) and
    400 (four).
    """
    model = suspension(syn_tables, xf, XI, "A")
    me = master.extrapolated(model, N0, CELLS, BINS)
    d, e = {}, {}
    for n, strain in ((100, 2.5e5), (400, 1e5)):
        h = sampler.run(model, N0, n, strain=strain, seed=int(100 * xf) + n, replicas=8, threads=2,
                        obs_every=10.0)
        assert h["numbers"][tracer] == n // 100 and h["error_reliable"]
        d[n], e[n] = h["dhat"][tracer], h["dhat_err"][tracer]
    ext, err = (4 * d[400] - d[100]) / 3, np.hypot(4 * e[400], e[100]) / 3
    assert abs(ext - me["dhat"][tracer]) < 3 * err, (d, e, me["dhat"][tracer])
