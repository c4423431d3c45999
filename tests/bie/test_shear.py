"""Scene shear: small-deformation theory, mesh agreement, volume conservation."""
import dataclasses

import numpy as np
import pytest

from bie.scenes.driver import Output, run
from bie.scenes.shear import ShearConfig


def test_shear_smoke_coarse():
    s = run(ShearConfig(ca=0.2, nsub=1, strain=2.0))
    assert 0.1 < s["D"] < 0.5
    assert 10.0 < s["theta_deg"] < 45.0
    S = np.array(s["stresslet"])
    assert S[1, 1] < 0 < S[0, 1]          # tank-treading: S_yy < 0, S_xy > 0
    assert abs(np.trace(S)) < 1e-10
    assert abs(s["volume_error"]) <= 1e-3
    assert np.all(np.isfinite(s["history"]["D"]))


def _small_ca(nsub):
    ca = 0.01
    s = run(ShearConfig(ca=ca, nsub=nsub, strain=1.5))
    return s, 25.0 / 12.0 * ca


def test_small_deformation_nsub2():
    s, d_th = _small_ca(2)
    assert abs(s["D"] / d_th - 1) <= 0.03
    assert abs(s["theta_deg"] - 45.0) <= 2.0


@pytest.mark.slow
def test_small_deformation_nsub3():
    """Barthès-Biesel & Rallison (1981): D = (25/12) Ca, θ = 45° (nsub 3)."""
    s, d_th = _small_ca(3)
    assert abs(s["D"] / d_th - 1) <= 0.03
    assert abs(s["theta_deg"] - 45.0) <= 2.0


#: reduced bending modulus that keeps low-Ca shapes steady (``python -m benchmarks bie bending``)
EB = 1e-4


def _steady(ca, nsub, strain, bending, settle=2.0):
    """D and θ over strain ≥ settle: (mean D, relative range of D, range of θ)."""
    s = run(ShearConfig(ca=ca, nsub=nsub, strain=strain, bending=bending, every=0.25))
    t, d, th = (np.asarray(s["history"][k]) for k in ("strain", "D", "theta_deg"))
    sel = t >= settle
    return d[sel].mean(), np.ptp(d[sel]) / d[sel].mean(), np.ptp(th[sel]), s


@pytest.mark.slow
@pytest.mark.parametrize("ca", [0.01, 0.02])
def test_low_ca_with_bending_stays_steady_20_strain(ca):
    """nsub 3, E_b = 1e-4: steady for 20 strain units, D within 3 % of (25/12) Ca.

    Without bending the same membrane wrinkles at nsub 3 and D drifts by 8 % within
    8 strain units (next test).  Measured: Ca 0.02 D range 8e-5 (relative) over
    strain 2–8.  Long: ~15 min (Ca 0.02) and ~30 min (Ca 0.01) on one core.
    """
    d, d_range, th_range, s = _steady(ca, 3, 20.0, EB)
    assert abs(d / (25.0 / 12.0 * ca) - 1) <= 0.03
    assert d_range <= 0.01 and th_range <= 0.5
    assert abs(s["volume_error"]) <= 1e-3 and s["min_quality"] > 0.3


@pytest.mark.slow
def test_low_ca_without_bending_wrinkles():
    """The defect bending removes: Ca 0.02, nsub 3, E_b = 0 drifts (D range > 3 %, θ < 41°)."""
    d, d_range, th_range, s = _steady(0.02, 3, 8.0, 0.0)
    assert d_range > 0.03 and th_range > 1.0


@pytest.mark.slow
def test_low_ca_with_bending_fine_mesh():
    """nsub 4 (2562 nodes), Ca 0.02, E_b = 1e-4: steady over strain 1–3.

    The 20-strain run (66 min on two threads, data/benchmarks/bending_long.csv) measured
    D 0.041624, range 5.1e-6 relative over strain 2–20, θ 42.69°, −0.10 % from (25/12) Ca;
    at Ca 0.01 (150 min on two threads) D 0.020794, range 2.4e-6, θ 43.84°,
    −0.19 % from (25/12) Ca.
    """
    d, d_range, th_range, _ = _steady(0.02, 4, 3.0, EB, settle=1.0)
    assert abs(d / (25.0 / 12.0 * 0.02) - 1) <= 0.03
    assert d_range <= 0.01 and th_range <= 0.5


@pytest.mark.slow
@pytest.mark.parametrize("ca", [0.2, 0.5])
def test_mesh_agreement_and_volume(ca):
    """D at nsub 2 and 3 within 3 %; volume error ≤ 1e-3 over 20 strain units."""
    s2 = run(ShearConfig(ca=ca, nsub=2, strain=20.0))
    s3 = run(ShearConfig(ca=ca, nsub=3, strain=20.0))
    assert abs(s2["D"] / s3["D"] - 1) <= 0.03
    for s in (s2, s3):
        assert abs(s["volume_error"]) <= 1e-3
        assert s["D_drift"] < 1e-2


def test_resumed_shear_takes_the_same_steps(tmp_path, monkeypatch):
    """Stopped by Ctrl-C within a step and resumed from its checkpoint, a shear run gives
    the history and shape of one never stopped, bit for bit; a finished run's checkpoint
    continues to a longer strain as a run started for it."""
    from bie.scenes.base import Scene

    ref = run(ShearConfig(ca=0.2, nsub=1, strain=3.0))
    longer = run(ShearConfig(ca=0.2, nsub=1, strain=4.0))
    ckpt = tmp_path / "shear.npz"
    velocities = Scene.velocities
    calls = [0]

    def interrupted(self, xs):
        calls[0] += 1
        if calls[0] == 101:                       # the first stage of step 51 (of 82)
            raise KeyboardInterrupt
        return velocities(self, xs)

    config = ShearConfig(ca=0.2, nsub=1, strain=3.0, checkpoint_every=0.5)
    monkeypatch.setattr(Scene, "velocities", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run(config, Output(checkpoint=ckpt))
    monkeypatch.setattr(Scene, "velocities", velocities)
    from margio.files import checkpoint_meta

    meta = checkpoint_meta(ckpt)
    assert 1.0 < meta["t"] < 2.5 and meta["steps"] == 50
    resumed = Output(checkpoint=ckpt, resume=True)
    out = run(config, resumed)
    assert out["steps"] == ref["steps"] and out["history"] == ref["history"]
    assert out["D"] == ref["D"] and out["stresslet"] == ref["stresslet"]
    assert out["wall_s"] >= meta["wall_total"]
    # the finished run's checkpoint: the same summary without a step, or on to strain 4
    again = run(config, resumed)
    assert again["steps"] == ref["steps"] and again["D"] == ref["D"]
    on = run(dataclasses.replace(config, strain=4.0), resumed)
    # not bit for bit: the strain-3 run's last step lands on 3.0 exactly, the strain-4 run's
    # on its record time 0.1 + 0.1 + … (one rounding apart); the steps are the same
    assert on["steps"] == longer["steps"]
    for key in ("strain", "D", "theta_deg"):
        assert np.allclose(on["history"][key], longer["history"][key], rtol=1e-12, atol=1e-12)
    assert abs(on["D"] - longer["D"]) <= 1e-12


def test_shear_resume_refuses_what_it_cannot_continue(tmp_path):
    ckpt = tmp_path / "shear.npz"
    resumed = Output(checkpoint=ckpt, resume=True)
    with pytest.raises(ValueError, match="needs a checkpoint"):
        run(ShearConfig(ca=0.2, nsub=1, strain=1.0), Output(resume=True))
    with pytest.raises(ValueError, match="no checkpoint"):
        run(ShearConfig(ca=0.2, nsub=1, strain=1.0), resumed)
    with pytest.raises(ValueError, match="checkpoint_every"):
        ShearConfig(ca=0.2, nsub=1, strain=1.0, checkpoint_every=float("nan"))
    run(ShearConfig(ca=0.2, nsub=1, strain=1.0), Output(checkpoint=ckpt))
    with pytest.raises(ValueError, match=r"another shear run: ca 0.2 \(asked 0.3\)"):
        run(ShearConfig(ca=0.3, nsub=1, strain=1.0), resumed)
    with pytest.raises(ValueError, match="bending 0.0 \\(asked 0.001\\)"):
        run(ShearConfig(ca=0.2, nsub=1, strain=1.0, bending=1e-3), resumed)
    with pytest.raises(ValueError, match="past the strain 0.5"):
        run(ShearConfig(ca=0.2, nsub=1, strain=0.5), resumed)
