"""Species of unequal rest radii in the HMC sampler and the master equation.

A species of radius r lives in [r, H - r] (its wall-contact planes), a pair (a, b) collides
within delta_cut (r_a + r_b)/2 at the rate sigma_ab |delta|/L, sigma_ab = (r_a + r_b)/2, and a
displacement is damped over the capsule's own radius (hmc.model).  The tables are
hmc.synthetic.sized_tables': red cells ``r`` (radius 1) and small stiff ``p`` (radius 0.5),
which the larger partner displaces far more than they displace it.
"""
import numpy as np
import pytest

from hmc import _kernels as K
from hmc import master, sampler, synthetic, tables
from hmc.model import mixture
from hmc.tables import combine
from margio.tables import TableError

from .test_hmc_kernels import kernel_equals_reference

H = 2 / 0.197
N0, XI = 0.026, 0.23
RADII = {"r": 1.0, "p": 0.5}
AMP = {"r": 0.05, "p": 0.005}
COEF = {"rr": 0.25, "pp": 0.1, "pr": 0.4, "rp": 0.05}


@pytest.fixture(scope="module")
def sized(tmp_path_factory):
    folder = synthetic.sized_tables(tmp_path_factory.mktemp("sized"), RADII, AMP, COEF)
    return tables.load_tables(folder, 0.197, species=("r", "p"), radii=RADII)


def _model(T, xp=0.2, xi=XI, radii=RADII):
    return mixture(T.migration, T.collision, {"r": 1 - xp, "p": xp}, T.H, T.delta_cut, xi, radii=radii)


def test_the_model_carries_each_pairs_cutoff_cross_section_and_region(sized):
    m = _model(sized)
    assert m.radii == {"r": 1.0, "p": 0.5} and not m.equal_radii
    assert m.cutoff("r", "r") == 2.5 and m.cutoff("p", "r") == m.cutoff("r", "p") == 1.875
    assert m.cutoff("p", "p") == 1.25 and m.cross_section("p", "r") == 0.75
    # each species' curve spans its own accessible region
    assert m.velocity["p"].x[0] == 0.5 and m.velocity["p"].x[-1] == H - 0.5
    assert m.velocity["r"].x[0] == 1.0
    ns, *_, rad, cut, sig = sampler.pack_model(m)
    assert list(rad) == [1.0, 0.5] and list(cut) == [2.5, 1.875, 1.875, 1.25]
    assert list(sig) == [1.0, 0.75, 0.75, 0.5]


def test_tables_of_another_radius_are_refused(sized, tmp_path):
    folder = synthetic.sized_tables(tmp_path, RADII, AMP, COEF)
    with pytest.raises(TableError, match="radius 0.5 .*radius 1"):
        tables.load_tables(folder, 0.197, species=("r", "p"))  # p's tables say 0.5
    with pytest.raises(ValueError, match="not loaded"):
        tables.load_tables(folder, 0.197, species=("r", "p"), radii={**RADII, "q": 2.0})
    with pytest.raises(ValueError, match="radius of species 'p'"):
        mixture(sized.migration, sized.collision, {"r": 0.5, "p": 0.5}, H, 2.5, radii={"p": H})


def _packed_inputs(m, seed, N):
    packed = sampler.pack_model(m)
    rng = np.random.default_rng(seed)
    sp = rng.integers(0, 2, N).astype(np.int64)
    lo = packed[-3][sp]
    return packed, rng.uniform(lo, H - lo), sp, N / (0.093 * H)


@pytest.mark.parametrize("migrate", [True, False])
def test_kernel_matches_the_eager_reference_with_unequal_radii(sized, migrate):
    # displacements x 8 and a few centres near their wall-contact planes: the wall rule is exercised
    big = {p: combine([c], [8.0]) for p, c in sized.collision.items()}
    m = mixture(sized.migration, big, {"r": 0.5, "p": 0.5}, H, 2.5, XI, radii=RADII)
    packed, y0, sp, L = _packed_inputs(m, 2, 16)
    rad = packed[-3]
    y0[:6] = np.where(np.arange(6) % 2, H - rad[sp[:6]] - 0.3, rad[sp[:6]] + 0.3)
    c = kernel_equals_reference(packed, y0, sp, H, L, 80, 7, migrate)
    assert c[K.C_ACCEPTED] > 50 and c[K.C_WALL_COLLISION] > 0


@pytest.mark.parametrize("seed,N", [(1, 30), (2, 100)])
def test_collision_rate_is_the_sum_of_the_pairs_rates(sized, seed, N):
    """Fixed configuration: accepted collisions arrive at sum over pairs of sigma_ab |delta|/L,
    |delta| <= cut_ab, and candidates at the majorant N(N-1)/2 max(sigma cut)/L."""
    m = _model(sized, 0.5)
    packed, y, sp, L = _packed_inputs(m, seed, N)
    cut, sig = packed[-2], packed[-1]
    i, j = np.triu_indices(N, 1)
    d = np.abs(y[i] - y[j])
    p = sp[i] * 2 + sp[j]
    nu = (sig[p] * d * (d <= cut[p])).sum() / L
    T = 3e3
    yy = y.copy()
    _, _, c, _ = K.simulate(yy, sp, *packed, H, L, 50, T / 50, 10, 1, np.uint64(seed + 9), False, False, 0)
    np.testing.assert_array_equal(yy, y)
    assert abs(c[K.C_ACCEPTED] - nu * T) < 3 * np.sqrt(nu * T)
    lam = 0.5 * N * (N - 1) * 2.5 / L
    assert abs(c[K.C_CANDIDATES] - lam * T) < 3 * np.sqrt(lam * T)
    # the equal-radius rate would be wrong by more than the noise (the test has power)
    nu1 = (d * (d <= 2.5)).sum() / L
    assert abs(c[K.C_ACCEPTED] - nu1 * T) > 5 * np.sqrt(nu1 * T)


def test_each_species_stays_in_its_own_region_and_the_small_one_reaches_beyond(sized):
    # xi = 1: each species' own migration (the suspension mean would carry r's lift into y < 1)
    m = _model(sized, 0.3, xi=1.0)
    raw = sampler.replica(m, N0, 60, 3000.0, seed=4, obs_every=5.0, n_bins=40)
    y, sp = raw["y"], raw["sp"]
    r, p = y[sp == 0], y[sp == 1]
    assert r.min() >= 1.0 and r.max() <= H - 1.0
    assert p.min() >= 0.5 and p.max() <= H - 0.5
    # the bins are over [0.5, H - 0.5]; the two outer ones on each side lie below y = 1:
    # only the small species is ever seen there
    hist = raw["hist"].sum(axis=0)
    outer = [0, 1, 38, 39]
    assert hist[0, outer].sum() == 0 and hist[1, outer].sum() > 0
    with pytest.raises(ValueError, match="its species"):
        sampler.replica(m, N0, 60, 3000.0, seed=4, y0=np.full(60, 0.7))


def test_offset_nodes_between_grids_are_exact_and_meet_the_one_grid_rule():
    """The trapezoid rule of two grids (pair_offset_nodes): at equal widths it is the hat rule of one
    grid (offset_nodes) to rounding; at unequal widths its rate is the exact mean of |s| 1[|s| <= cut]
    over the two cells (midpoint sums of 4000^2 point pairs: error < 1e-9)."""
    M, lo = 64, 1.0
    h = (H - 2 * lo) / M
    c = lo + h * (np.arange(M) + 0.5)
    for cut in (2.5, 1.0, 0.3 * h):
        k, l, s, w = master.pair_offset_nodes(c, h, c, h, cut)
        m, s1, w1 = master.offset_nodes(h, cut)
        kk = np.repeat(np.arange(M), m.size)
        ll = kk - np.tile(m, M)
        ok = (ll >= 0) & (ll < M)
        R, R1 = np.zeros((M, M)), np.zeros((M, M))
        np.add.at(R, (k, l), w)
        np.add.at(R1, (kk[ok], ll[ok]), np.tile(w1, M)[ok])
        np.testing.assert_allclose(R, R1, atol=1e-13 * R1.max(), rtol=0)
    ha, hb = 0.1, 0.037
    cb = np.array([1.03, 1.05, 1.2, 3.45, 3.5, 3.52])  # inside, across s = 0, across the cut-off
    k, l, s, w = master.pair_offset_nodes(np.array([1.0]), ha, cb, hb, 2.5)
    x = (np.arange(4000) + 0.5) / 4000 - 0.5
    for j in range(cb.size):
        sd = (1.0 + ha * x)[:, None] - (cb[j] + hb * x)[None, :]
        exact = np.mean(np.abs(sd) * (np.abs(sd) <= 2.5))
        assert abs(w[l == j].sum() - exact) < 1e-9


def test_master_with_unequal_radii_conserves_and_tends_to_the_equal_radius_model(sized):
    """Radii 0.5 and 0.5 (one grid) against 0.5 and 0.5 + 1e-7 (two grids): the same state to O(1e-7)."""
    T = sized
    one = master.solve(_model(T, 0.4, radii={"r": 0.5, "p": 0.5}), N0, cells=128)
    two = master.solve(_model(T, 0.4, radii={"r": 0.5 + 1e-7, "p": 0.5}), N0, cells=128)
    assert one.y.ndim == 1 and two.y.shape == (2, 128)
    for a in ("r", "p"):
        assert two.dhat[a] == pytest.approx(one.dhat[a], abs=1e-6)
        np.testing.assert_allclose(two.nhat[a], one.nhat[a], atol=1e-5)
    res = master.solve(_model(T, 0.4), N0, cells=128)
    M = 128
    for q, a in enumerate(("r", "p")):
        # every species keeps its number and n-hat its normalisation over its own region
        assert res.N[q * M:(q + 1) * M].sum() == pytest.approx({"r": 0.6, "p": 0.4}[a] * N0 * H, rel=1e-12)
        lo, hi = (1.0, H - 1.0) if a == "r" else (0.5, H - 0.5)
        assert res.nhat[a].mean() == pytest.approx(H / (hi - lo), rel=1e-12)
    b = res.binned(40)
    # the binned profiles are over the small species' region [0.5, H - 0.5] (bins 0.229 wide): r is
    # absent from the two outer bins (y < 0.958), present in the third, which its plane y = 1 cuts
    assert list(b["r"][:2]) == [0.0, 0.0] and b["r"][2] > 0 and b["p"][0] > 0
    d = res.to_dict(n_bins=40)
    assert d["radii"] == RADII and set(d["nhat"]["y"]) == {"r", "p"} and len(d["nhat_binned"]["y"]) == 40


def test_a_small_species_split_in_two_halves_gives_the_same_profiles(sized):
    T = sized
    mig = {**T.migration, "q": T.migration["p"]}
    col = dict(T.collision)
    col.update({"rq": col["rp"], "qr": col["pr"], "pq": col["pp"], "qp": col["pp"], "qq": col["pp"]})
    whole = master.solve(_model(T, 0.3), N0, cells=128)
    split = master.solve(mixture(mig, col, {"r": 0.7, "p": 0.1, "q": 0.2}, H, T.delta_cut, XI,
                                 radii={**RADII, "q": 0.5}), N0, cells=128)
    for a, b in (("r", "r"), ("p", "p"), ("q", "p")):
        assert split.dhat[a] == pytest.approx(whole.dhat[b], abs=1e-9)


def test_hmc_matches_master_for_a_size_mismatched_pair(sized):
    """The agreement test of the binary (tests/hmc/test_hmc_agreement.py) for radii 1 and 0.5."""
    from .test_hmc_agreement import check

    check(_model(sized, 0.3), seed=41, strain=(2e5, 2e5), cells=640)


def _hmc(*args):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "hmc", *map(str, args)], capture_output=True, text=True)


def test_cli_of_a_mixture_of_unequal_radii(tmp_path):
    import json

    folder = synthetic.sized_tables(tmp_path / "t", RADII, AMP, COEF)
    common = ["--tables", folder, "--n0", N0, "--xi", XI, "--fractions", "r=0.7,p=0.3"]
    r = _hmc("master", *common, "--radii", "p=0.5", "--cells", 128, "--no-grid-error", "--out", tmp_path / "m.json",
             "--nhat-csv", tmp_path / "m.csv")
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / "m.json").read_text())
    assert m["radii"] == RADII and len((tmp_path / "m.csv").read_text().splitlines()) == 41
    r = _hmc("run", *common, "--radii", "p=0.5", "--np", 100, "--strain", 4000, "--obs-every", 2,
             "--out", tmp_path / "r.json")
    assert r.returncode == 0, r.stderr
    h = json.loads((tmp_path / "r.json").read_text())
    assert h["radii"] == RADII and h["nhat"]["y"][0] == pytest.approx(0.5 + (H - 1) / 80)
    # in time: each species on its own grid, the CSV with a y column per species
    r = _hmc("master", *common, "--radii", "p=0.5", "--cells", 64, "--transient", 20, "--every", 10,
             "--out", tmp_path / "t.json", "--nhat-csv", tmp_path / "t.csv")
    assert r.returncode == 0, r.stderr
    t = json.loads((tmp_path / "t.json").read_text())
    assert t["y"]["p"][0] == pytest.approx(0.5 + (H - 1) / 128) and t["y"]["r"][0] == pytest.approx(1 + (H - 2) / 128)
    assert (tmp_path / "t.csv").read_text().splitlines()[0] == "y_r,nhat_r,y_p,nhat_p"
    # tables of radius 0.5 read as radius 1, a radius for an absent species, the binary: one-line refusals
    for extra, message in ((["--out", tmp_path / "x.json"], "radius 0.5 .*radius 1"),
                           (["--radii", "q=2", "--out", tmp_path / "x.json"], "not in --fractions: q"),
                           (["--radii", "p=6", "--out", tmp_path / "x.json"], "--radii must be in")):
        r = _hmc("master", *common, *extra)
        assert r.returncode == 2 and __import__("re").search(message, r.stderr), r.stderr
        assert len(r.stderr.strip().splitlines()) == 1
