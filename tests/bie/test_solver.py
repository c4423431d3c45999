"""Solver: dt policies, tasks at a cadence, stop conditions, what the summary reports."""
import numpy as np
import pytest

from bie.capsule import Capsule
from bie.flows import SimpleShear
from bie.scenes.base import Scene
from bie.solver import AutoDt, FixedDt, Solver, dt_policy


def _solver(**kw):
    return Solver(Scene([Capsule.sphere(1, 0.3)], SimpleShear()), **kw)


def test_tasks_run_at_their_cadence_and_steps_land_on_them():
    s = _solver()
    seen_a, seen_b = [], []
    s.add_task(lambda sv: seen_a.append(sv.t), 0.1)
    s.add_task(lambda sv: seen_b.append(sv.t), 0.25)
    assert s.evolve(0.5) is None
    assert np.allclose(seen_a, np.arange(1, 6) * 0.1)
    assert np.allclose(seen_b, [0.25, 0.5])
    assert s.t == pytest.approx(0.5)


def test_stop_condition_ends_the_run_with_its_reason():
    s = _solver()
    s.add_task(lambda sv: None, 0.1)
    s.add_stop(lambda sv: "enough" if sv.t >= 0.3 - 1e-12 else None)
    assert s.evolve(5.0) == "enough"
    assert s.t == pytest.approx(0.3)


def test_stats_report_the_last_step_taken():
    """A fixed dt larger than the analysis interval is shortened: dt says what was taken."""
    s = _solver(dt_policy=FixedDt(0.4))
    s.add_task(lambda sv: None, 0.1)
    s.evolve(0.3)
    st = s.stats()
    assert st["dt"] == pytest.approx(0.1) and st["dt_requested"] == 0.4
    assert st["dt_policy"] == "fixed" and st["steps"] == 3
    assert st["dt_shortened"] and st["dt_mean"] == pytest.approx(0.1)
    auto = _solver()
    auto.evolve(0.05)
    assert auto.stats()["dt"] == auto.last_dt and "dt_requested" not in auto.stats()


def test_auto_dt_is_factor_times_stable_time():
    s = _solver(dt_policy=AutoDt(0.25))
    cap = s.capsules[0]
    assert s.dt_policy(s) == pytest.approx(0.25 * cap.stable_time())
    assert isinstance(dt_policy(None, 0.5), AutoDt) and isinstance(dt_policy(0.1), FixedDt)
    with pytest.raises(ValueError):
        FixedDt(0.0)
    with pytest.raises(ValueError):
        AutoDt(-1.0)


def test_auto_dt_scales_with_the_schemes_stability_interval():
    from bie import schemes

    for name in ("rk3", "rkc4"):
        s = _solver(dt_policy=AutoDt(0.25, ramp=0.0), scheme=name)   # Ca 0.3
        want = 0.25 * min(schemes.STEP_SCALE[name] * 0.3, 1.0) * s.capsules[0].stable_time() / 0.3
        assert s.dt_policy(s) == pytest.approx(want)
    assert schemes.STEP_SCALE["rkc4"] > 4.8
    # the advective cap h_min is not stretched: rkc4 at Ca 0.3 is at it (4.9 · 0.3 > 1)
    s = _solver(dt_policy=AutoDt(1.0, ramp=0.0), scheme="rkc4")
    from bie import mesh as M
    assert s.dt_policy(s) == pytest.approx(M.min_edge(s.capsules[0].x, s.capsules[0].faces))


def test_a_stretched_step_ramps_up_over_the_first_strain():
    """rkc4's step starts at Heun's and reaches its own at the ramp's end; Heun's never changes;
    a negative ramp is refused."""
    from bie import schemes

    s = _solver(dt_policy=AutoDt(0.25, ramp=2.0), scheme="rkc4")
    base = s.capsules[0].stable_time()                       # Ca 0.3: min(Ca, 1)·h
    h = base / 0.3
    assert s.dt_policy(s) == pytest.approx(0.25 * base)
    s.t = 1.0                                                 # halfway: scale (1 + 4.9)/2
    half = 1.0 + (schemes.STEP_SCALE["rkc4"] - 1.0) / 2
    assert s.dt_policy(s) == pytest.approx(0.25 * min(half * 0.3, 1.0) * h)
    s.t = 2.5
    assert s.dt_policy(s) == pytest.approx(0.25 * h)          # the advective cap, 4.9·0.3 > 1
    r = _solver(dt_policy=AutoDt(0.25, ramp=2.0))
    r.t = 1.0
    assert r.dt_policy(r) == pytest.approx(0.25 * base)
    with pytest.raises(ValueError, match="ramp"):
        AutoDt(0.5, ramp=-1.0)


def test_rkc4_at_its_longer_step_keeps_the_shape_of_heun_at_a_short_one():
    """A Ca 0.2 capsule in shear to strain 2 (nsub 2, still deforming): rkc4 at dt factor
    0.5 (after the ramp a step 4.9× Heun's at 0.5, 2.45× per evaluation) against rk2 at 0.125."""
    from bie.scenes.driver import run
    from bie.scenes.shear import ShearConfig

    ref = run(ShearConfig(ca=0.2, nsub=2, strain=2.0, dt_factor=0.125, every=2.0))
    got = run(ShearConfig(ca=0.2, nsub=2, strain=2.0, dt_factor=0.5, every=2.0, scheme="rkc4"))
    # ("dt" is the last, shortened step; the first strain ramps up from Heun's step)
    assert 10 * got["steps"] < ref["steps"]
    assert got["D"] == pytest.approx(ref["D"], rel=1e-3)
    assert got["theta_deg"] == pytest.approx(ref["theta_deg"], abs=0.1)


def test_the_largest_volume_error_of_the_run_is_kept():
    s = _solver(dt_policy=AutoDt(1.0))
    seen = []
    for _ in range(6):
        s.step()
        c = s.capsules[0]
        seen.append(abs(c.volume(s.positions()[0]) / c.volume0 - 1.0))
    st = s.stats()
    assert st["volume_error_max"] == [pytest.approx(max(seen), rel=1e-12)]
    assert st["volume_error_max"][0] >= abs(st["volume_error"][0]) * (1 - 1e-12) and max(seen) > 0


def test_scheme_sees_no_solver_state():
    """Two identical steps from the same state give the same result (no state set in rhs)."""
    a, b = _solver(), _solver()
    a.step(0.01)
    b.step(0.01)
    assert np.array_equal(a.state, b.state)
    assert np.array_equal(a.volume_removed, b.volume_removed) and a.volume_removed[0] > 0


def test_progress_of_a_resumed_run_uses_this_sessions_pace(monkeypatch):
    """Resumed at half the strain, a quarter more done in 10 s: 10 s remain (not 3.3 s)."""
    import types

    from bie import solver as S

    clock = iter([0.0, 10.0])
    monkeypatch.setattr(S.time, "perf_counter", lambda: next(clock))
    lines = []
    p = S.Progress(lines.append, "run", 100.0, start=0.5)
    p(types.SimpleNamespace(t=75.0))
    assert lines and "remaining ~10s" in lines[0], lines


def test_progress_of_a_scene_with_its_own_end_names_the_strain_as_a_limit():
    """A collision ends at a separation: its strain bound (44) is printed as a limit."""
    import types

    from bie import solver as S

    lines = []
    S.Progress(lines.append, "collide", 44.0, fraction=lambda s: 0.5, interval=-1)(types.SimpleNamespace(t=5.0))
    S.Progress(lines.append, "shear", 10.0)(types.SimpleNamespace(t=10.0))
    assert "strain 5.00 (limit 44)" in lines[0] and "/44" not in lines[0], lines
    assert "strain 10.00/10" in lines[1], lines


def test_a_folded_element_stops_the_step_unless_the_fold_check_is_off():
    """Two neighbouring nodes swapped fold the elements between them: the step is refused
    (BlowUp naming the capsule) by default; Checks(fold=False), for a diagnosis, lets it pass."""
    import re

    from bie.errors import BlowUp
    from bie.solver import Checks
    from margio.runfolder import FOLD_FAILURE

    loose = dict(volume_tol=0.5, area_jump=1.0)   # the swap moves the volume by 2 %
    s = _solver(checks=Checks(**loose))
    x = s.positions()[0].copy()
    a, b = s.capsules[0].faces[0, :2]
    x[[a, b]] = x[[b, a]]
    with pytest.raises(BlowUp, match=f"capsule 0 has {re.escape(FOLD_FAILURE)}") as e:
        s._check(x.ravel(), 0.01)
    assert e.value.capsule == 0
    _solver(checks=Checks(fold=False, **loose))._check(x.ravel(), 0.01)


@pytest.mark.parametrize("sig", ["SIGTERM", "SIGINT"])
def test_a_signal_inside_a_step_waits_for_the_step_and_its_tasks(tmp_path, sig):
    """A signal arriving inside a step (here sent by a task that runs before the record's, on
    a step landing on the record time) is raised once the step and all its tasks are done: the
    state saved then resumes to the steps, time and state of the run never stopped."""
    import os
    import signal

    from bie.checkpoint import Checkpoint
    from bie.solver import Terminated

    path = tmp_path / "c.npz"
    signum = getattr(signal, sig)

    def evolve(resume=False, send_at=None):
        s = _solver()
        ck = Checkpoint(path if send_at is not None or resume else None, 10.0, {}, resume=resume)
        ck.restore(s)
        sent = []

        def sender(sv):
            if send_at is not None and not sent and sv.t >= send_at - 1e-12:
                sent.append(sv.t)
                os.kill(os.getpid(), signum)

        s.add_task(sender, 0.1)
        s.tasks[-1].next = 0.1 * (np.floor(s.t / 0.1 + 1e-9) + 1)
        s.add_task(lambda sv: None, 0.1)
        s.tasks[-1].next = 0.1 * (np.floor(s.t / 0.1 + 1e-9) + 1)
        ck.attach(s, s.tasks[-1], lambda: {})
        with ck.guard(s, lambda: {}):
            s.evolve(0.5)
        return s

    with pytest.raises(KeyboardInterrupt if sig == "SIGINT" else Terminated):
        evolve(send_at=0.3)
    resumed, never = evolve(resume=True), evolve()
    assert resumed.steps == never.steps and resumed.t == never.t
    assert np.array_equal(resumed.state, never.state)
