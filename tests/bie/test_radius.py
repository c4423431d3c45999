"""Capsules of any rest radius r, with Ca defined on their own radius (G = μγ̇r/Ca).

Stokes flow has no length scale of its own: a capsule of radius r at its own Ca, in a scene
whose lengths (heights, offsets, separations, gaps) are all scaled by r, is the unit capsule's
scene magnified by r. Its positions, velocities and displacements scale by r, its Taylor
deformation and time steps do not, its stresslet scales by r³. Each scene is checked against
that at radius 2, and the unequal pair against the far-field argument for which of two
capsules a collision displaces more.
"""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from bie.capsule import Capsule, write_shape
from bie.scenes.collide import CollideConfig
from bie.scenes.driver import Output, radius_record, run
from bie.scenes.migrate import MigrateConfig
from bie.scenes.shear import ShearConfig

R = 2.0


def test_unit_capsule_is_unchanged_by_the_radius_option():
    a = Capsule.sphere(2, 0.3, (0.5, 1.0, 0.0), bending=1e-3)
    b = Capsule.sphere(2, 0.3, (0.5, 1.0, 0.0), bending=1e-3, radius=1.0)
    assert np.array_equal(a.x, b.x) and a.membrane.G == b.membrane.G == 1.0 / 0.3
    assert a.stable_time() == b.stable_time()
    fa, ea = a.membrane.forces(a.x * 1.01)
    fb, eb = b.membrane.forces(b.x * 1.01)
    assert np.array_equal(fa, fb) and ea == eb
    # checkpoints of unit capsules keep their configuration records
    assert radius_record(1.0) == {} and radius_record(1.0, 1.0) == {}
    assert radius_record(0.5) == {"radius": 0.5} and radius_record(1.0, 0.5) == {"radii": [1.0, 0.5]}


def test_membrane_of_radius_r_has_modulus_r_over_ca_and_scaled_forces():
    unit = Capsule.sphere(1, 0.2, bending=1e-2)
    big = Capsule.sphere(1, 0.2, bending=1e-2, radius=R)
    assert big.membrane.G == pytest.approx(R / 0.2, rel=1e-15)
    assert big.volume() == pytest.approx(R ** 3 * unit.volume(), rel=1e-12)
    # the same strain of the rest shape: nodal forces G·(length) scale by r², energy by r³
    stretch = np.diag([1.2, 0.9, 1.0])
    fu, eu = unit.membrane.forces(unit.x @ stretch)
    fb, eb = big.membrane.forces(big.x @ stretch)
    np.testing.assert_allclose(fb, R ** 2 * fu, rtol=1e-12, atol=1e-12 * np.abs(fb).max())
    assert eb == pytest.approx(R ** 3 * eu, rel=1e-12)
    # the relaxation time μh/G does not depend on r at one Ca
    assert big.stable_time() == pytest.approx(unit.stable_time(), rel=1e-12)


def test_shear_of_radius_r_is_the_unit_capsule_magnified():
    a = run(ShearConfig(ca=0.2, nsub=1, strain=2.0), Output())
    b = run(ShearConfig(ca=0.2, nsub=1, strain=2.0, radius=R), Output())
    assert b["radius"] == R and a["radius"] == 1.0
    assert b["steps"] == a["steps"]
    assert b["D"] == pytest.approx(a["D"], rel=1e-10)
    assert b["theta_deg"] == pytest.approx(a["theta_deg"], rel=1e-10)
    np.testing.assert_allclose(np.array(b["stresslet"]), R ** 3 * np.array(a["stresslet"]),
                               rtol=1e-9, atol=1e-9 * R ** 3)


def test_wall_migration_of_radius_r_at_height_r_y0_is_r_times_the_unit_velocity():
    kw = dict(ca=0.2, nsub=1, transient=1.0, window=1.0, max_strain=3.0)
    a = run(MigrateConfig(y0=1.5, **kw), Output())
    b = run(MigrateConfig(y0=1.5 * R, radius=R, **kw), Output())
    assert b["steps"] == a["steps"]
    assert a["vm"] > 0
    assert b["vm"] == pytest.approx(R * a["vm"], rel=1e-9)


def test_migrate_refuses_a_start_that_overlaps_the_wall_at_its_radius():
    with pytest.raises(ValueError, match="radius 2"):
        MigrateConfig(ca=0.2, y0=2.0, radius=R)
    MigrateConfig(ca=0.2, y0=2.0, radius=0.5)   # a small capsule fits there


def test_collision_of_radius_r_pair_is_the_unit_collision_magnified():
    a = run(CollideConfig(ca=(0.2, 0.2), offset=0.5, nsub=1, x0=3, x_end=3), Output())
    b = run(CollideConfig(ca=(0.2, 0.2), offset=0.5 * R, radii=(R, R), nsub=1, x0=3 * R,
                          x_end=3 * R, far_gap=R), Output())
    assert b["radii"] == [R, R] and b["symmetric"]
    assert b["steps"] == a["steps"]
    np.testing.assert_allclose(b["Delta"], R * np.array(a["Delta"]), rtol=1e-9)
    assert b["min_gap"] == pytest.approx(R * a["min_gap"], rel=1e-9)


def test_a_small_capsule_passing_a_large_one_moves_about_the_radius_ratio_cubed_more():
    """Each capsule is carried by its partner's disturbance flow, whose leading far-field
    term is the partner's stresslet, ∝ μγ̇ r³ at one Ca: the larger capsule is displaced
    less, by about (r_small/r_large)³ = 0.125 (equal and opposite contact forces on Stokes
    drags ∝ r would instead give r_small/r_large = 0.5). Measured at nsub 1: 0.117."""
    s = run(CollideConfig(ca=(0.1, 0.1), offset=0.5, radii=(0.5, 1.0), nsub=1, x0=4, x_end=4), Output())
    assert not s["symmetric"]
    small, large = s["Delta"]
    assert small > 0 and large > 0
    ratio = large / small
    assert 0.125 * 0.8 < ratio < 0.125 * 1.2, ratio


def test_a_shape_of_another_radius_is_refused(tmp_path):
    cap = Capsule.sphere(1, 0.2, radius=R)
    path = tmp_path / "shape.vtu"
    write_shape(path, cap)
    assert Capsule.from_shape(path, 0.2, nsub=1, radius=R).radius == R
    with pytest.raises(ValueError, match="rest radius 2"):
        Capsule.from_shape(path, 0.2, nsub=1)


def test_cli_radius_options(tmp_path):
    out = tmp_path / "s.vtu"
    r = subprocess.run([sys.executable, "-m", "bie", "shear", "--ca", "0.2", "--radius", "0.5", "--nsub", "1",
                        "--strain", "0.2", "--out", str(out), "--quiet"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert json.loads(out.with_suffix(".json").read_text())["radius"] == 0.5
    r = subprocess.run([sys.executable, "-m", "bie", "collide", "--ca", "0.2", "0.2", "--offset", "1",
                        "--radii", "0.5", "1", "--shapes", str(out), str(out), "--nsub", "1",
                        "--out", str(tmp_path / "c.json")], capture_output=True, text=True)
    assert r.returncode != 0 and "rest radius 0.5" in r.stderr and "radius 1" in r.stderr
    r = subprocess.run([sys.executable, "-m", "bie", "shear", "--ca", "0.2", "--radius", "0", "--nsub", "1",
                        "--out", str(out)], capture_output=True, text=True)
    assert r.returncode != 0 and "radius" in r.stderr


def test_slit_table_holds_for_a_capsule_of_another_radius():
    """The slit's tabulated remainder about the capsule (slit_method table) against the GGEM
    sum itself, for a capsule of radius 1.5 (measured: 2e-5 apart; radius 0.5: 2e-4)."""
    kw = dict(ca=0.2, y0=2.5, radius=1.5, geometry="slit", nsub=1, transient=1.0, window=1.0, max_strain=3.0)
    table = run(MigrateConfig(slit_method="table", **kw), Output())
    ggem = run(MigrateConfig(slit_method="ggem", **kw), Output())
    assert table["steps"] == ggem["steps"]
    assert table["vm"] == pytest.approx(ggem["vm"], rel=1e-3)
