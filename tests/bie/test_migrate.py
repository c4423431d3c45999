"""Scene migrate: wall-induced migration of a capsule, far-field law, slit table."""
import numpy as np
import pytest

from bie import tables as T
from bie.errors import GeometryError
from bie.scenes import migrate as MG
from bie.scenes.driver import Output, run


def migrate(ca, y0, **settings):
    """The summary of a migrate run of Ca ``ca`` held at ``y0``."""
    return run(MG.MigrateConfig(ca=ca, y0=y0, **settings))


@pytest.fixture(scope="module")
def vm_points(shapes):
    out = {}
    for ca in (0.2, 0.5):
        path, summary = shapes[ca]
        s_yy = summary["stresslet"][1][1]
        runs = [migrate(ca, y0, nsub=2, shape=path) for y0 in (2.0, 3.0, 5.0)]
        out[ca] = (runs, s_yy)
    return out


def test_migration_away_from_wall_and_decaying(vm_points):
    for ca, (runs, _) in vm_points.items():
        vm = np.array([r["vm"] for r in runs])
        assert np.all(vm > 0), (ca, vm)
        assert np.all(np.diff(vm) < 0), (ca, vm)
        assert all(r["converged"] for r in runs)
        assert all(abs(r["y_mean"] - r["y0"]) < 1e-9 for r in runs)


def test_floppy_migrates_faster(vm_points):
    vs = np.array([r["vm"] for r in vm_points[0.2][0]])
    vf = np.array([r["vm"] for r in vm_points[0.5][0]])
    assert np.all(vf > vs)


def test_far_field_ratio_tends_to_one(vm_points):
    for ca, (runs, s_yy) in vm_points.items():
        ratio = np.array([r["vm"] / T.far_field_velocity(r["y0"], s_yy) for r in runs])
        assert np.all(ratio < 1.0)                 # far field overestimates near the wall
        assert np.all(np.diff(ratio) > 0)          # and the ratio rises towards 1
        assert ratio[-1] > 0.85


def test_slit_table_is_odd_and_fits_points(vm_points):
    runs, s_yy = vm_points[0.2]
    y, vm, _ = T.migration_table([r["y_mean"] for r in runs], [r["vm"] for r in runs],
                                  s_yy, confinement=0.197)
    H = 2 / 0.197
    assert y[0] > 1.0 and y[-1] < H - 1.0 and np.all(np.diff(y) > 0)
    assert np.allclose(vm, -vm[::-1], atol=1e-12)             # odd about H/2
    assert vm[0] > 0 > vm[-1]
    vw, _ = T.fit_wall_velocity([r["y_mean"] for r in runs], [r["vm"] for r in runs], s_yy)
    for r in runs:
        assert abs(vw(r["y0"]) / r["vm"] - 1) < 1e-12          # passes through the BI points
    # above the highest point the far-field law takes over as O(a²/y²) fades
    ff = T.far_field_velocity(40.0, s_yy)
    assert abs(vw(40.0) / ff - 1) < 0.01


def test_start_overlapping_wall_is_error():
    with pytest.raises(ValueError, match="overlaps the wall"):
        MG.MigrateConfig(ca=0.2, y0=1.05, nsub=1)


def test_wall_approach_is_error(monkeypatch):
    monkeypatch.setattr(MG, "MIN_WALL_GAP", 0.15)
    with pytest.raises((GeometryError, ValueError), match="wall"):
        migrate(0.5, 1.12, nsub=1, transient=0.5, window=0.5, max_strain=3.0)


@pytest.mark.slow
def test_nsub2_nsub3_agree_at_y2(tmp_path):
    from bie.scenes.shear import ShearConfig
    vals = []
    for nsub in (2, 3):
        path = tmp_path / f"s{nsub}.vtu"
        run(ShearConfig(ca=0.2, nsub=nsub, strain=8.0), Output(shape=path))
        vals.append(migrate(0.2, 2.0, nsub=nsub, shape=path)["vm"])
    assert abs(vals[0] / vals[1] - 1) <= 0.05


# ------------------------------------------------------------------ the slit
def test_slit_migration_is_odd_about_the_midplane():
    """In the slit the capsule at y0 and its mirror at H − y0 migrate oppositely,
    and at the midplane not at all (nsub 1, short runs, the same settings)."""
    kw = dict(nsub=1, transient=0.5, window=0.5, max_strain=1.5, geometry="slit", box=12.0)
    h = 2 / 0.197
    lo = migrate(0.2, 2.5, **kw)
    hi = migrate(0.2, h - 2.5, **kw)
    mid = migrate(0.2, h / 2, **kw)
    assert lo["vm"] > 0 and lo["geometry"] == "slit" and lo["H"] == pytest.approx(h)
    assert hi["vm"] == pytest.approx(-lo["vm"], rel=2e-3)
    assert abs(mid["vm"]) <= 2e-3 * lo["vm"]


def test_slit_migrate_takes_alpha_from_its_capsule():
    """One capsule in the 2H box: the cutoff of its node density (capped at a quarter
    period), a coarse grid, where the box rule would take 2a and an 88-point grid."""
    from bie.scenes.migrate import _geometry
    from bie.slit import SlitSettings

    h = 2 / 0.197
    green, centre = _geometry(MG.MigrateConfig(ca=0.2, y0=2.0, nsub=2, geometry="slit"))
    assert green.settings.cutoff == pytest.approx(0.25 * 2 * h)
    box_rule = SlitSettings.for_tolerance(2 * h, h, 2 * h, 1e-4)
    assert green.settings.nx < box_rule.nx / 2 and green.settings.ny < box_rule.ny / 2
    import numba

    assert green.stokes.workers == numba.get_num_threads()  # FFTs on the kernels' threads


def test_slit_start_overlapping_upper_wall_is_error():
    with pytest.raises(ValueError, match="upper wall"):
        MG.MigrateConfig(ca=0.2, y0=9.5, nsub=1, geometry="slit")
    with pytest.raises(ValueError, match="geometry"):
        MG.MigrateConfig(ca=0.2, y0=2.0, nsub=1, geometry="tube")


def test_slit_table_from_slit_runs_is_odd_and_passes_the_points():
    from bie.tables import slit_migration_table

    h = 2 / 0.197
    y = np.array([1.5, 2.0, 3.0, 4.0])
    v = 0.01 / y**2 * (1 - y**2 / (h - y) ** 2) * (1 + 0.1 / y)
    yy, vm, _ = slit_migration_table(y, v, -0.5, 0.197, n=401)
    assert np.allclose(vm, -vm[::-1], atol=1e-15)
    assert abs(np.interp(h / 2, yy, vm)) <= 1e-12
    assert np.allclose(np.interp(y, yy, vm), v, rtol=2e-3)
    with pytest.raises(ValueError, match="must lie in"):
        slit_migration_table(np.array([2.0, 6.0]), np.array([0.01, -0.01]), -0.5, 0.197)


def test_slit_table_and_ggem_give_the_same_migration():
    """The tabulated remainder (the default; built at tol 1e-6) against the GGEM sum every
    evaluation at that tolerance: one table for the whole run (the box moves with the
    capsule), the same v_m (a residue: 1 % of the capsule's speed) to 2e-5."""
    kw = dict(nsub=1, transient=0.5, window=0.5, max_strain=1.5, geometry="slit", box=12.0)
    tab = migrate(0.2, 1.6, **kw)
    ggem = migrate(0.2, 1.6, slit_method="ggem", slit_tol=1e-6, **kw)
    assert tab["slit_method"] == "table" and tab["slit_table_builds"] == 1
    assert ggem["slit_table_builds"] == 0 and tab["steps"] == ggem["steps"]
    assert tab["vm"] == pytest.approx(ggem["vm"], rel=2e-5)
    with pytest.raises(ValueError, match="slit method"):
        MG.MigrateConfig(ca=0.2, y0=1.6, slit_method="fmm", **kw)
