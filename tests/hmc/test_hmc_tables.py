"""Table loading/validation, interpolation, cases, xi mixing, wall factor."""

import shutil

import numpy as np
import pytest

from hmc import tables as tb
from hmc.model import case_transform, suspension
from hmc.tables import TableError

H = 2 / 0.197


def _copy(syn_dir, tmp_path):
    d = tmp_path / "t"
    shutil.copytree(syn_dir, d)
    return d


@pytest.mark.parametrize(
    "fname,content,needle",
    [
        ("migration_s.csv", "y,v\n1.5,0.1\n2,0.05\n", "missing column 'vm'"),
        ("migration_s.csv", "y,vm\n1.5,0.1\n2,nan\n3,0.0\n", "line 3"),
        ("migration_s.csv", "y,vm\n1.5,0.1\n1.5,0.05\n3,0.0\n", "strictly increasing"),
        ("migration_s.csv", "y,vm\n0.5,0.1\n2,0.05\n", "accessible region"),
        ("migration_s.csv", "y,vm\n1.5,0.1\n20,0.05\n", "outside the slit"),
        ("migration_s.csv", "y,vm\n1.5,abc\n2,0.05\n", "not a number"),
        ("migration_s.csv", "y,vm\n1.5,0.1\n", "at least 2 data rows"),
        ("collision_ss.csv", "delta,Delta\n0,0.1\n1,0.05\n", "line 2"),
        ("collision_ss.csv", "delta,Delta\n1,0.1\n3,0.05\n", "delta_cut"),
        ("collision_sf.csv", "delta,Delta\n1,inf\n2,0.05\n", "NaN/inf"),
    ],
)
def test_loader_errors_name_file_row_problem(syn_dir, tmp_path, fname, content, needle):
    d = _copy(syn_dir, tmp_path)
    (d / fname).write_text(content)
    with pytest.raises(TableError) as e:
        tb.load_tables(d, 0.197)
    msg = str(e.value)
    assert fname in msg and needle in msg
    rule = "migration_table" if fname.startswith("migration") else "collision_table"
    assert rule in msg


def test_missing_table_and_pure_suspension_needs_own_files_only(syn_dir, tmp_path):
    d = tmp_path / "s_only"
    d.mkdir()
    for f in ("migration_s.csv", "collision_ss.csv"):
        shutil.copy(syn_dir / f, d / f)
    T = tb.load_tables(d, 0.197, species=("s",))
    assert T.species == ("s",)
    m = suspension(T, 0.0, 0.23, "A")
    assert m.species == ("s",)
    with pytest.raises(TableError, match="migration_f.csv"):
        tb.load_tables(d, 0.197)
    with pytest.raises(TableError, match="case B needs"):
        suspension(T, 0.0, 0.23, "B")


def test_antisymmetrised_and_linear_exact(syn_tables):
    v = syn_tables.migration["s"]
    y = np.linspace(1, H - 1, 1001)
    np.testing.assert_allclose(v(y), -v(H - y), atol=1e-15)
    # the synthetic table is already odd: linear interpolation reproduces its nodes
    yt = np.linspace(1.0, H - 1.0, 81)
    np.testing.assert_allclose(v(yt), 0.02 * (1 / yt**2 - 1 / (H - yt) ** 2), rtol=1e-12, atol=1e-15)
    assert v.x[0] == 1.0 and v.x[-1] == H - 1.0


def test_no_rounding_sized_segments(syn_tables):
    # x ∪ (H - x) of a symmetric table gives pairs 1e-15 apart; the sampler would
    # cross each as a segment of its own (slope from rounding noise)
    for case in ("A", "B", "C"):
        m = suspension(syn_tables, 0.5, 0.23, case)
        for c in m.velocity.values():
            assert np.diff(c.x).min() > 1e-6
            assert c.x[0] == 1.0 and c.x[-1] == H - 1.0


def test_merge_nodes():
    x = tb.merge_nodes([0.0, 1.0, 2.0], [1.0 + 1e-14, 2.0 - 1e-13, 0.5])
    np.testing.assert_array_equal(x, [0.0, 0.5, 1.0, 2.0])
    # the end node survives a merge (it is the wall-contact plane)
    assert tb.merge_nodes([0.0, 1.0], [1.0 - 1e-12])[-1] == 1.0


def test_antisymmetrisation_of_asymmetric_table():
    y = np.array([1.2, 2.0, 5.0, 8.0, 9.0])
    vm = np.array([0.05, 0.02, 0.001, -0.03, -0.06])
    c = tb.migration_curve(y, vm, H)
    q = np.linspace(1, H - 1, 333)

    def lin(p):  # linear interpolation with linear extrapolation
        return np.interp(p, y, vm) + np.where(p < y[0], (p - y[0]) * (vm[1] - vm[0]) / (y[1] - y[0]), 0) + np.where(
            p > y[-1], (p - y[-1]) * (vm[-1] - vm[-2]) / (y[-1] - y[-2]), 0)

    np.testing.assert_allclose(c(q), 0.5 * (lin(q) - lin(H - q)), atol=1e-14)


def test_delta_zero_beyond_cut_and_constant_below_first(syn_tables):
    d = syn_tables.collision["sf"]
    assert d.x[0] == 0.0 and d.x[-1] == pytest.approx(2.5)
    assert abs(d(2.5)) < 1e-15  # synthetic Delta vanishes at the cut


def test_delta_linear_below_first_offset_constant_above_last():
    c = tb.collision_curve(np.array([0.125, 0.25, 1.0, 2.0]), np.array([0.385, 0.346, 0.18, 0.06]), 2.5)
    slope = (0.346 - 0.385) / 0.125
    for q in (0.0, 0.03125, 0.0625, 0.1):
        assert c(q) == pytest.approx(0.385 + slope * (q - 0.125), abs=1e-14)
    assert c(2.2) == c(2.5) == pytest.approx(0.06)
    assert c.x[0] == 0.0 and c.x[-1] == 2.5


def test_case_transformations_exact(syn_tables):
    mig, col = syn_tables.migration, syn_tables.collision
    y = np.linspace(1, H - 1, 777)
    dl = np.linspace(0, 2.5, 555)
    mB, cB = case_transform(mig, col, "B")
    for s in "sf":
        np.testing.assert_allclose(mB[s](y), 0.5 * (mig["s"](y) + mig["f"](y)), rtol=0, atol=1e-16)
    for p in ("ss", "ff"):
        np.testing.assert_allclose(cB[p](dl), 0.5 * (col["ss"](dl) + col["ff"](dl)), atol=1e-16)
    for p in ("sf", "fs"):
        np.testing.assert_array_equal(cB[p](dl), col[p](dl))
    mC, cC = case_transform(mig, col, "C")
    for s in "sf":
        np.testing.assert_array_equal(mC[s](y), mig[s](y))
    mean4 = sum(col[p](dl) for p in tb.PAIRS) / 4
    for p in tb.PAIRS:
        np.testing.assert_allclose(cC[p](dl), mean4, atol=1e-16)
    mA, cA = case_transform(mig, col, "A")
    assert all(mA[s] is mig[s] for s in "sf") and all(cA[p] is col[p] for p in tb.PAIRS)
    with pytest.raises(ValueError):
        case_transform(mig, col, "D")


@pytest.mark.parametrize("xf,xi", [(0.3, 0.23), (0.5, 0.63), (0.9, 0.0), (0.1, 1.0)])
def test_xi_mixing_exact(syn_tables, xf, xi):
    m = suspension(syn_tables, xf, xi, "A")
    y = np.linspace(1, H - 1, 501)
    vs, vf = syn_tables.migration["s"](y), syn_tables.migration["f"](y)
    mean = (1 - xf) * vs + xf * vf
    np.testing.assert_allclose(m.velocity["s"](y), xi * vs + (1 - xi) * mean, atol=1e-16)
    np.testing.assert_allclose(m.velocity["f"](y), xi * vf + (1 - xi) * mean, atol=1e-16)


def test_pure_suspension_species(syn_tables):
    assert suspension(syn_tables, 1.0, 0.23).species == ("f",)
    m = suspension(syn_tables, 0.0, 0.23)
    y = np.linspace(1, H - 1, 11)
    np.testing.assert_array_equal(m.velocity["s"](y), syn_tables.migration["s"](y))
    for bad in ((-0.1, 0.2), (1.1, 0.2), (0.5, -0.1), (0.5, 1.5)):
        with pytest.raises(ValueError):
            suspension(syn_tables, *bad)


def test_pchip_option(syn_dir):
    T = tb.load_tables(syn_dir, 0.197, interp="pchip")
    y = np.linspace(1.05, H - 1.05, 400)
    exact = 0.02 * (1 / y**2 - 1 / (H - y) ** 2)
    Tl = tb.load_tables(syn_dir, 0.197)
    # for this smooth curve the monotone cubic is the more accurate interpolant
    err_p = np.abs(T.migration["s"](y) - exact).max()
    err_l = np.abs(Tl.migration["s"](y) - exact).max()
    assert err_p < err_l
    np.testing.assert_allclose(T.migration["s"](y), -T.migration["s"](H - y), atol=1e-15)
