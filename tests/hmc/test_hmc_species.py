"""Mixtures of any number of species (hmc.model.mixture) in the master equation and the HMC.

The binary is the mixture {s: 1 - X_f, f: X_f} bit for bit; a species split into two
identical halves is the same suspension (the master equation is linear in the partner
densities, so the halves share the species' profile); and a three-species mixture's HMC meets
its master equation as the binary's does (tests/hmc/test_hmc_agreement.py).
"""
import numpy as np
import pytest

from hmc import master, sampler
from hmc.model import check_names, mixture, suspension
from hmc.tables import combine

N0, XI = 0.026, 0.23


def _binary(T, xf):
    return mixture(T.migration, T.collision, {"s": 1.0 - xf, "f": xf}, T.H, T.delta_cut, XI)


def test_the_binary_is_the_mixture_of_its_two_species(syn_tables):
    for xf in (0.0, 0.3, 1.0):
        a, b = suspension(syn_tables, xf, XI), _binary(syn_tables, xf)
        assert a.species == b.species and a.fractions == {**{"s": 1 - xf, "f": xf}}
        ra, rb = master.solve(a, N0, cells=128), master.solve(b, N0, cells=128)
        for sp in a.species:
            assert ra.dhat[sp] == rb.dhat[sp]
            assert np.array_equal(ra.nhat[sp], rb.nhat[sp])
    a, b = suspension(syn_tables, 0.3, XI), _binary(syn_tables, 0.3)
    ha = sampler.replica(a, N0, 40, 2000.0, seed=5)
    hb = sampler.replica(b, N0, 40, 2000.0, seed=5)
    assert ha["numbers"] == hb["numbers"] == {"s": 28, "f": 12}
    assert np.array_equal(ha["y"], hb["y"]) and np.array_equal(ha["dhat"], hb["dhat"])


def _split(T):
    """The binary with its floppy species split into f and g, identical in every curve."""
    mig = {**T.migration, "g": T.migration["f"]}
    col = dict(T.collision)
    for a in ("s", "f"):
        col[a + "g"] = T.collision[a + "f"]
        col["g" + a] = T.collision["f" + a]
    col["gg"] = T.collision["ff"]
    return mig, col


@pytest.mark.parametrize("xf", [0.2, 0.5])
def test_a_species_split_in_two_identical_halves_gives_the_same_profiles(syn_tables, xf):
    T = syn_tables
    mig, col = _split(T)
    whole = master.solve(suspension(T, xf, XI), N0, cells=256)
    split = master.solve(mixture(mig, col, {"s": 1 - xf, "f": xf / 2, "g": xf / 2}, T.H, T.delta_cut, XI),
                         N0, cells=256)
    assert split.model.species == ("s", "f", "g")
    assert split.dhat["s"] == pytest.approx(whole.dhat["s"], abs=1e-9)
    for sp in ("f", "g"):
        assert split.dhat[sp] == pytest.approx(whole.dhat["f"], abs=1e-9)
        np.testing.assert_allclose(split.nhat[sp], whole.nhat["f"], atol=1e-8)
    # and unequal halves too: each half has the whole species' profile
    split = master.solve(mixture(mig, col, {"s": 1 - xf, "f": xf / 4, "g": 3 * xf / 4}, T.H, T.delta_cut, XI),
                         N0, cells=256)
    for sp in ("f", "g"):
        assert split.dhat[sp] == pytest.approx(whole.dhat["f"], abs=1e-9)


def _three(T):
    """s, f and an intermediate species m (every curve the mean of s's and f's)."""
    half = [0.5, 0.5]
    mig = {**T.migration, "m": combine([T.migration["s"], T.migration["f"]], half)}
    col = dict(T.collision)
    for a in ("s", "f"):
        col[a + "m"] = combine([T.collision[a + "s"], T.collision[a + "f"]], half)
        col["m" + a] = combine([T.collision["s" + a], T.collision["f" + a]], half)
    col["mm"] = combine([T.collision[p] for p in ("ss", "sf", "fs", "ff")], [0.25] * 4)
    return mig, col


def test_three_species_order_between_their_stiffness(syn_tables):
    T = syn_tables
    mig, col = _three(T)
    r = master.solve(mixture(mig, col, {"s": 0.4, "m": 0.3, "f": 0.3}, T.H, T.delta_cut, XI), N0, cells=256)
    assert r.to_dict()["fractions"] == {"s": 0.4, "m": 0.3, "f": 0.3}
    # the intermediate species lies between the stiff (nearer the walls) and the floppy one
    assert r.dhat["s"] > r.dhat["m"] > r.dhat["f"]


def test_three_species_hmc_matches_the_master_equation(syn_tables):
    from .test_hmc_agreement import check

    T = syn_tables
    mig, col = _three(T)
    check(mixture(mig, col, {"s": 0.4, "m": 0.3, "f": 0.3}, T.H, T.delta_cut, XI), seed=33,
          strain=(2e5, 2e5), cells=640)


def test_bad_mixtures_are_refused(syn_tables):
    T = syn_tables
    with pytest.raises(ValueError, match="sum to 1"):
        mixture(T.migration, T.collision, {"s": 0.5, "f": 0.4}, T.H, T.delta_cut)
    with pytest.raises(ValueError, match="in \\[0, 1\\]"):
        mixture(T.migration, T.collision, {"s": 1.5, "f": -0.5}, T.H, T.delta_cut)
    with pytest.raises(ValueError, match="needs the curves of m, sm"):
        mixture(T.migration, T.collision, {"s": 0.5, "m": 0.5}, T.H, T.delta_cut)
    with pytest.raises(ValueError, match="begins the other"):
        check_names(["s", "st"])
    with pytest.raises(ValueError, match="one particle of each"):
        sampler.species_numbers({"s": 0.4, "m": 0.3, "f": 0.3}, 2, ("s", "m", "f"))
    with pytest.raises(ValueError, match="X_m"):
        sampler.check_species_numbers({"s": 0.5, "m": 0.0004, "f": 0.4996}, 1000, ("s", "m", "f"))


def _hmc(*args):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "hmc", *map(str, args)], capture_output=True, text=True)


@pytest.fixture
def split_tables(syn_dir, tmp_path):
    """The synthetic tables with a species g whose tables are f's."""
    import shutil

    for f in syn_dir.iterdir():
        shutil.copy(f, tmp_path / f.name)
    shutil.copy(syn_dir / "migration_f.csv", tmp_path / "migration_g.csv")
    for a in "sf":
        shutil.copy(syn_dir / f"collision_{a}f.csv", tmp_path / f"collision_{a}g.csv")
        shutil.copy(syn_dir / f"collision_f{a}.csv", tmp_path / f"collision_g{a}.csv")
    shutil.copy(syn_dir / "collision_ff.csv", tmp_path / "collision_gg.csv")
    return tmp_path


def test_cli_master_of_a_named_mixture(split_tables, tmp_path):
    import json

    common = ["--tables", split_tables, "--n0", N0, "--xi", XI, "--cells", 128, "--no-grid-error"]
    r = _hmc("master", *common, "--fractions", "s=0.5,f=0.25,g=0.25", "--out", tmp_path / "three.json",
             "--nhat-csv", tmp_path / "three.csv")
    assert r.returncode == 0, r.stderr
    r = _hmc("master", *common, "--xf", 0.5, "--out", tmp_path / "two.json")
    assert r.returncode == 0, r.stderr
    three, two = (json.loads((tmp_path / f).read_text()) for f in ("three.json", "two.json"))
    assert three["species"] == ["s", "f", "g"] and three["fractions"] == {"s": 0.5, "f": 0.25, "g": 0.25}
    assert three["dhat"]["s"] == pytest.approx(two["dhat"]["s"], abs=1e-9)
    assert three["dhat"]["g"] == pytest.approx(two["dhat"]["f"], abs=1e-9)
    assert (tmp_path / "three.csv").read_text().splitlines()[0] == "y,nhat_s,nhat_f,nhat_g"


@pytest.mark.parametrize("args,message", [
    (["--fractions", "s=0.5,f=0.5", "--xf", "0.5"], "give --xf .* or --fractions"),
    ([], "give --xf .* or --fractions"),
    (["--fractions", "s=0.5,f=0.5", "--case", "B"], "control case of the binary"),
    (["--fractions", "s=0.5,f=0.4"], "summing to 1"),
    (["--fractions", "s=0.5,q=0.5"], "missing table .*migration_q.csv"),
    (["--fractions", "s=0.5,f"], "'f' is not NAME=X"),
    (["--fractions", "s=0.5,st=0.5"], "begins the other"),
])
def test_cli_refuses_a_bad_mixture_in_one_line(split_tables, tmp_path, args, message):
    import re

    r = _hmc("master", "--tables", split_tables, "--n0", N0, "--xi", XI, *args, "--out", tmp_path / "x.json")
    assert r.returncode == 2 and re.search(message, r.stderr), r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and not (tmp_path / "x.json").exists()


def test_cli_run_of_a_named_mixture(split_tables, tmp_path):
    import json

    r = _hmc("run", "--tables", split_tables, "--n0", N0, "--xi", XI, "--fractions", "s=0.5,f=0.25,g=0.25",
             "--np", 100, "--strain", 4000, "--obs-every", 2, "--out", tmp_path / "r.json")
    assert r.returncode == 0, r.stderr
    out = json.loads((tmp_path / "r.json").read_text())
    assert out["numbers"] == {"s": 50, "f": 25, "g": 25} and out["fractions"] == {"s": 0.5, "f": 0.25, "g": 0.25}
    assert out["xf"] is None and out["xf_actual"] is None
    assert set(out["dhat"]) == {"s", "f", "g"} and all(0 < d < 1 for d in out["dhat"].values())
    # N_p that cannot hold the fractions is refused before the run
    r = _hmc("run", "--tables", split_tables, "--n0", N0, "--xi", XI, "--fractions", "s=0.5,f=0.25,g=0.25",
             "--np", 10, "--out", tmp_path / "x.json")
    assert r.returncode == 2 and "--fractions/--np" in r.stderr, r.stderr
