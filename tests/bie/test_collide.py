"""Scene collide: pair symmetry, far-field switch, start/end independence, overlap errors."""
import dataclasses

import numpy as np
import pytest

from bie import mesh
from bie.errors import GeometryError
from bie import tables as T
from bie.scenes import collide as C
from bie.scenes.driver import Output, run

FAST = dict(nsub=1, x0=3.0, x_end=3.0)


def collide(ca1, ca2, offset, **settings):
    """The summary of a collision of Ca (ca1, ca2) at the offset δ."""
    return run(C.CollideConfig(ca=(ca1, ca2), offset=offset, **settings))


def test_symmetric_pair_equals_full_run():
    a = collide(0.3, 0.3, 0.6, symmetric=True, **FAST)
    b = collide(0.3, 0.3, 0.6, symmetric=False, **FAST)
    assert a["symmetric"] and not b["symmetric"]
    assert abs(a["Delta"][0] / b["Delta"][0] - 1) <= 1e-6
    assert abs(b["Delta"][1] / b["Delta"][0] - 1) <= 1e-6      # the full run is symmetric
    assert a["Delta"][0] > 0


def test_far_field_switch_changes_delta_little():
    """At the production mesh (nsub 2) the point-force far field moves Δ by ≤ 0.5 %."""
    kw = dict(nsub=2, x0=3.0, x_end=3.0)
    near_only = collide(0.3, 0.3, 0.6, far_gap=np.inf, **kw)
    switched = collide(0.3, 0.3, 0.6, **kw)
    assert switched["far_evaluations"] > 0 and near_only["far_evaluations"] == 0
    assert abs(switched["Delta"][0] / near_only["Delta"][0] - 1) <= 0.005


def test_heterogeneous_pair_runs_both():
    s = collide(0.2, 0.5, 0.6, **FAST)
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
    d, v = T.collision_table(runs, 1)
    assert np.allclose(d, [0.5, 1.0]) and np.allclose(v, [0.15, 0.1])
    with pytest.raises(ValueError, match="repeated"):
        T.collision_table(runs + [runs[0]], 0)


def test_bad_input():
    with pytest.raises(ValueError, match="offset must be > 0"):
        C.CollideConfig(ca=(0.2, 0.2), offset=0.0, nsub=1)
    with pytest.raises(ValueError, match="Ca2 must be > 0"):
        C.CollideConfig(ca=(0.2, -1.0), offset=0.5, nsub=1)


def test_resumed_collision_takes_the_same_steps(tmp_path, monkeypatch):
    """Stopped by Ctrl-C within a step and resumed from its checkpoint, a collision gives
    the trajectory and Δ of one never stopped, bit for bit."""
    from bie.scenes.base import SymmetricPair

    config = C.CollideConfig(ca=(0.2, 0.2), offset=1.0, nsub=1, x0=2.0, x_end=2.0)
    ref = run(config)
    ckpt = tmp_path / "pair.npz"
    velocities = SymmetricPair.velocities
    calls = [0]

    def interrupted(self, xs):
        calls[0] += 1
        if calls[0] == 151:                       # the first stage of a step past strain 2.5
            raise KeyboardInterrupt
        return velocities(self, xs)

    monkeypatch.setattr(SymmetricPair, "velocities", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run(dataclasses.replace(config, checkpoint_every=0.5), Output(checkpoint=ckpt))
    monkeypatch.setattr(SymmetricPair, "velocities", velocities)
    with np.load(ckpt) as z:
        import json
        meta = json.loads(str(z["meta"]))
    assert 2.0 < meta["t"] < ref["strain"] - 1.0 and 0 < meta["steps"] < ref["steps"]
    resumed = Output(checkpoint=ckpt, resume=True)
    out = run(config, resumed)
    assert out["steps"] == ref["steps"] and out["trajectory"] == ref["trajectory"]
    assert out["Delta"] == ref["Delta"] and out["near_evaluations"] == ref["near_evaluations"]
    # the checkpoint of the finished run resumes to the same result without a step
    again = run(config, resumed)
    assert again["steps"] == ref["steps"] and again["Delta"] == ref["Delta"]


def test_resume_refuses_what_it_cannot_continue(tmp_path):
    ckpt = tmp_path / "pair.npz"
    config = C.CollideConfig(ca=(0.2, 0.2), offset=1.0, nsub=1, x0=2.0, x_end=2.0)
    resumed = Output(checkpoint=ckpt, resume=True)
    with pytest.raises(ValueError, match="needs a checkpoint"):
        run(config, Output(resume=True))
    with pytest.raises(ValueError, match="no checkpoint"):
        run(config, resumed)
    with pytest.raises(ValueError, match="checkpoint_every"):
        dataclasses.replace(config, checkpoint_every=0.0)
    with pytest.raises(GeometryError, match="not separated"):
        run(dataclasses.replace(config, max_strain=1.0), Output(checkpoint=ckpt))
    with pytest.raises(ValueError, match=r"another collision: ca \[0.2, 0.2\] \(asked \[0.3, 0.3\]\)"):
        run(dataclasses.replace(config, ca=(0.3, 0.3)), resumed)
    with pytest.raises(ValueError, match="dt_factor"):
        run(dataclasses.replace(config, dt_factor=0.25), resumed)
    with pytest.raises(ValueError, match="snapshots"):
        run(config, Output(checkpoint=ckpt, resume=True, snapshots=tmp_path / "s.pvd"))
    # a run stopped at max_strain continues to the end from its checkpoint
    out = run(config, resumed)
    assert out["strain"] > 1.0 and out["Delta"][0] > 0


@pytest.mark.slow
def test_start_and_end_distance_independence(shapes):
    path = shapes[0.2][0]
    base = collide(0.2, 0.2, 0.5, nsub=2, shapes=(path, path))
    far = collide(0.2, 0.2, 0.5, nsub=2, shapes=(path, path), x0=1.5 * C.X0,
                        x_end=1.5 * C.X_END)
    assert abs(far["Delta"][0] / base["Delta"][0] - 1) <= 0.02


@pytest.mark.slow
def test_nearly_rigid_pair_has_no_net_displacement():
    # δ = 2: the pair passes 0.36a apart and behaves as rigid spheres (Δ = 0 by reversibility)
    s = collide(0.005, 0.005, 2.0, nsub=2, x0=3.0, x_end=3.0)
    assert abs(s["Delta"][0]) <= 0.02


@pytest.mark.slow
def test_close_pair_displacement_falls_with_stiffness():
    """At δ = 1, nsub 2, E_b = 1e-4: Δ falls with Ca, the pair comes closer, and the contact
    deformation (max D during the pass − D before it) scales like Ca.

    Measured (python -m benchmarks bie rigid --nsub 2 --ca 0.02 0.01 0.005 --bending 1e-4):
    Δ 0.154, 0.135, 0.102; min node gap 0.146, 0.110, 0.065; D_max − D_before 0.029, 0.018,
    0.0092.  Numerically converged at nsub 2: dt/2 changes Δ(Ca 0.005) by < 1e-5 relative,
    Dunavant 4 with near 3 and 6 subdivision levels by −0.21 %.
    """
    r = {ca: collide(ca, ca, 1.0, nsub=2, x0=3.0, x_end=3.0, bending=1e-4)
         for ca in (0.02, 0.005)}
    d = {ca: v["Delta"][0] for ca, v in r.items()}
    assert 0.0 < d[0.005] < 0.8 * d[0.02]
    assert r[0.005]["min_gap"] < 0.6 * r[0.02]["min_gap"]
    flat = {}
    for ca, v in r.items():
        t, d1 = np.asarray(v["trajectory"]["strain"]), np.asarray(v["trajectory"]["D1"])
        flat[ca] = d1.max() - d1[np.searchsorted(t, 1.0)]      # before contact: strain 1
    ratio = (flat[0.02] / 0.02) / (flat[0.005] / 0.005)
    assert 0.5 < ratio < 1.25


def test_partners_of_different_mesh_levels():
    """A scene of an nsub-1 and an nsub-2 capsule: each partner's own faces set its gap.

    (The bounding gap used the partner's faces for both surfaces: an IndexError.)
    The far-field point forces and the full quadrature agree at a moderate gap.
    """
    from bie.capsule import Capsule
    from bie.flows import SimpleShear
    from bie.scenes.base import Scene

    caps = [Capsule.sphere(1, 0.2, (-1.6, 0.3, 0.0)), Capsule.sphere(2, 0.5, (1.6, -0.3, 0.0))]
    x = [c.x * [1.1, 0.9, 1.0] for c in caps]       # deformed: membrane forces ≠ 0
    x = [xi - xi.mean(axis=0) + c.x.mean(axis=0) for xi, c in zip(x, caps)]
    near = Scene(caps, SimpleShear(), far_gap=np.inf).velocities(x)
    far = Scene(caps, SimpleShear(), far_gap=0.5).velocities(x)
    for a, b in zip(near, far):
        assert a.shape == b.shape and np.all(np.isfinite(a))
        assert np.abs(a - b).max() <= 0.05 * np.abs(a).max()


def test_shape_of_another_mesh_level_is_refused(tmp_path):
    from bie.capsule import Capsule, write_shape

    path = tmp_path / "n1.vtu"
    write_shape(path, Capsule.sphere(1, 0.2))
    with pytest.raises(ValueError, match="level-1 mesh but the run asks for nsub 2"):
        collide(0.2, 0.5, 0.5, nsub=2, shapes=(path, None))
