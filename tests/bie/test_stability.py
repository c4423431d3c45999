"""Numerical-stability stress tests: time-step limits, long runs, hard scenes.

Every hard scene below runs to its end, and each asserts that it does (a
regression to a blow-up fails it); the blow-up error's format is tested on a
forced case.
"""
import numpy as np
import pytest

from bie.errors import BieError, BlowUp
from bie.scenes.collide import CollideConfig
from bie.scenes.driver import run
from bie.scenes.migrate import MigrateConfig
from bie.scenes.shear import ShearConfig
from bie.solver import DT_FACTOR


def test_too_large_forced_dt_stops_with_named_cause():
    with pytest.raises(BlowUp, match=r"step \d+ .*(volume|area|inverted|quality|non-finite)"):
        run(ShearConfig(ca=0.2, nsub=2, strain=5.0, dt=0.4))


def test_blow_up_message_is_one_line_with_the_remedy():
    with pytest.raises(BieError) as info:
        run(ShearConfig(ca=0.2, nsub=2, strain=5.0, dt=0.4))
    msg = str(info.value)
    assert len(msg.splitlines()) == 1
    assert msg.startswith("step ") and "t = " in msg and "dt = " in msg and "volume error" in msg
    assert "reduce the time step" in msg and "refine the mesh" in msg


def test_very_stiff_capsule_runs():
    """Ca 0.01 settles within 0.5 strain: measured D 0.01914, 8 % below the small-deformation
    (25/12) Ca = 0.0208, the nsub-1 mesh's error (nsub 4 is within 0.2 %, docs/design.md).  2 %
    holds the number against changes of the time step or round-off, not against a wrong force."""
    s = run(ShearConfig(ca=0.01, nsub=1, strain=0.5))
    assert s["D"] == pytest.approx(0.01914, rel=0.02)
    assert s["D"] == pytest.approx(25 / 12 * 0.01, rel=0.1) and abs(s["volume_error"]) <= 1e-5


# The hard scenes below run to the end; a regression to a blow-up fails them.
def test_very_floppy_capsule_runs():
    s = run(ShearConfig(ca=2.0, nsub=1, strain=6.0))
    # measured D 0.7597 at strain 6 (nsub 1); 2 % as above
    assert s["D"] == pytest.approx(0.7597, rel=0.02) and abs(s["volume_error"]) <= 1e-3


def test_near_contact_collision_runs():
    s = run(CollideConfig(ca=(0.2, 0.2), offset=0.02, nsub=1, x0=2.5, x_end=2.5, max_strain=80.0))
    assert np.all(np.isfinite(s["Delta"])) and s["min_gap"] > 0.05
    # measured Δ 0.3673 (both capsules, the symmetric pair) and closest gap 0.130 at nsub 1: 3 %
    # for a displacement made in the near-contact passage, where the step matters most
    assert s["Delta"][0] == pytest.approx(0.3673, rel=0.03) and s["Delta"][1] == pytest.approx(s["Delta"][0])
    assert s["min_gap"] == pytest.approx(0.130, rel=0.1) and abs(s["volume_error"][0]) <= 1e-3


def test_capsule_near_wall_runs():
    s = run(MigrateConfig(ca=0.2, y0=1.2, nsub=1, transient=1.0, window=1.0, max_strain=4.0))
    assert np.isfinite(s["vm"]) and s["min_wall_gap"] > 0.1
    # measured v_m 0.0501 away from the wall at y 1.2 (nsub 1, one window): 3 %
    assert s["vm"] == pytest.approx(0.0501, rel=0.03) and abs(s["volume_error"][0]) <= 1e-3


@pytest.mark.slow
@pytest.mark.parametrize("nsub", [2, 3])
@pytest.mark.parametrize("ca", [0.05, 0.2, 0.5, 1.0])
def test_automatic_dt_below_stability_limit(ca, nsub):
    """The automatic dt is accurate, and 2× it is still stable: a margin of at least 2.

    Stable as in ``python -m benchmarks bie dt-sweep``: no blow-up and D within 2 % of the reference
    run.  The volume error is an accuracy bound for the automatic dt only: the
    correction removes the flux of one step, so its lag grows with dt (Ca 1, nsub 2:
    8e-4 at the automatic dt, 3.5e-3 at 2×, D the same to 1e-4).
    """
    auto = run(ShearConfig(ca=ca, nsub=nsub, strain=3.0, dt_factor=DT_FACTOR, every=3.0))
    assert np.isfinite(auto["D"]) and abs(auto["volume_error"]) <= 1e-3
    big = run(ShearConfig(ca=ca, nsub=nsub, strain=3.0, dt_factor=2 * DT_FACTOR, every=3.0))
    assert np.isfinite(big["D"]) and abs(big["D"] - auto["D"]) <= 0.02 * auto["D"]


@pytest.mark.slow
@pytest.mark.parametrize("ca", [0.2, 0.5])
def test_long_run_no_drift(ca):
    s = run(ShearConfig(ca=ca, nsub=2, strain=200.0, every=1.0))
    d = np.array(s["history"]["D"])
    t = np.array(s["history"]["strain"])
    late = d[t >= 150]
    assert late.max() - late.min() <= 1e-3
    assert abs(s["volume_error"]) <= 1e-3
    assert s["min_quality"] > 0.3          # elements stay far from degenerate
    assert s["area_ratio"] < 1.5
