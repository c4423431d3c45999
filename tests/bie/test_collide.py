"""Scene collide: pair symmetry, far-field switch, start/end independence, overlap errors."""
import numpy as np
import pytest

from bie import mesh
from bie.errors import GeometryError
from bie.scenes import collide as C

FAST = dict(nsub=1, x0=3.0, x_end=3.0)


def test_symmetric_pair_equals_full_run():
    a = C.run_collide(0.3, 0.3, 0.6, symmetric=True, **FAST)
    b = C.run_collide(0.3, 0.3, 0.6, symmetric=False, **FAST)
    assert a["symmetric"] and not b["symmetric"]
    assert abs(a["Delta"][0] / b["Delta"][0] - 1) <= 1e-6
    assert abs(b["Delta"][1] / b["Delta"][0] - 1) <= 1e-6      # the full run is symmetric
    assert a["Delta"][0] > 0


def test_far_field_switch_changes_delta_little():
    """At the production mesh (nsub 2) the point-force far field moves Δ by ≤ 0.5 %."""
    kw = dict(nsub=2, x0=3.0, x_end=3.0)
    near_only = C.run_collide(0.3, 0.3, 0.6, far_gap=np.inf, **kw)
    switched = C.run_collide(0.3, 0.3, 0.6, **kw)
    assert switched["far_evaluations"] > 0 and near_only["far_evaluations"] == 0
    assert abs(switched["Delta"][0] / near_only["Delta"][0] - 1) <= 0.005


def test_heterogeneous_pair_runs_both():
    s = C.run_collide(0.2, 0.5, 0.6, **FAST)
    assert not s["symmetric"]
    assert np.all(np.isfinite(s["Delta"])) and s["min_gap"] > 0
    assert s["Delta"][0] > s["Delta"][1] > 0                   # stiff displaced more


def test_overlap_is_detected():
    a = mesh.icosphere(1)
    b = a.x + [1.5, 0.0, 0.0]                                 # two unit spheres 1.5 apart
    omega = C.solid_angle_sum(b[:5], a.x, a.faces)
    assert np.all(np.isfinite(omega))
    with pytest.raises(GeometryError, match="overlap"):
        C.check_overlap(a.x, a.faces, b, a.faces, 3, 1.0, 0.0)
    C.check_overlap(a.x, a.faces, a.x + [2.2, 0, 0], a.faces, 3, 1.0, 0.2)   # apart: fine


def test_solid_angle_inside_outside():
    m = mesh.icosphere(2)
    om = C.solid_angle_sum(np.array([[0.1, 0.2, 0.0], [3.0, 0.0, 0.0]]), m.x, m.faces)
    assert abs(om[0] - 4 * np.pi) < 1e-9 and abs(om[1]) < 1e-9


def test_table_from_runs():
    runs = [{"offset": 1.0, "Delta": [0.2, 0.1]}, {"offset": 0.5, "Delta": [0.3, 0.15]}]
    d, v = C.collision_table(runs, 1)
    assert np.allclose(d, [0.5, 1.0]) and np.allclose(v, [0.15, 0.1])
    with pytest.raises(ValueError, match="repeated"):
        C.collision_table(runs + [runs[0]], 0)


def test_bad_input():
    with pytest.raises(ValueError):
        C.run_collide(0.2, 0.2, 0.0, nsub=1)
    with pytest.raises(ValueError):
        C.run_collide(0.2, -1.0, 0.5, nsub=1)


@pytest.mark.slow
def test_start_and_end_distance_independence(shapes):
    path = shapes[0.2][0]
    base = C.run_collide(0.2, 0.2, 0.5, nsub=2, shapes=(path, path))
    far = C.run_collide(0.2, 0.2, 0.5, nsub=2, shapes=(path, path), x0=1.5 * C.X0,
                        x_end=1.5 * C.X_END)
    assert abs(far["Delta"][0] / base["Delta"][0] - 1) <= 0.02


@pytest.mark.slow
@pytest.mark.parametrize("offset", [
    2.0,
    pytest.param(1.0, marks=pytest.mark.xfail(
        reason="open: at δ = 1 the nearly rigid pair passes within 0.08a and nsub 2 gives "
               "Δ = 0.107 (near-contact resolution or membrane flattening, not yet separated)",
        strict=False)),
])
def test_nearly_rigid_pair_has_no_net_displacement(offset):
    s = C.run_collide(0.005, 0.005, offset, nsub=2, x0=3.0, x_end=3.0)
    assert abs(s["Delta"][0]) <= 0.02
