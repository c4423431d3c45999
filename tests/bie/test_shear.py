"""Scene shear: small-deformation theory, mesh agreement, volume conservation."""
import numpy as np
import pytest

from bie.scenes.shear import run_shear


def test_shear_smoke_coarse():
    s = run_shear(0.2, nsub=1, strain=2.0)
    assert 0.1 < s["D"] < 0.5
    assert 10.0 < s["theta_deg"] < 45.0
    S = np.array(s["stresslet"])
    assert S[1, 1] < 0 < S[0, 1]          # tank-treading: S_yy < 0, S_xy > 0
    assert abs(np.trace(S)) < 1e-10
    assert abs(s["volume_error"]) <= 1e-3
    assert np.all(np.isfinite(s["history"]["D"]))


def _small_ca(nsub):
    ca = 0.01
    s = run_shear(ca, nsub=nsub, strain=1.5)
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


#: reduced bending modulus that keeps low-Ca shapes steady (benchmarks/bending.py)
EB = 1e-4


def _steady(ca, nsub, strain, bending, settle=2.0):
    """D and θ over strain ≥ settle: (mean D, relative range of D, range of θ)."""
    s = run_shear(ca, nsub=nsub, strain=strain, bending=bending, every=0.25)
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
    D 0.041624, range 5.1e-6 relative over strain 2–20, θ 42.69°, −0.10 % from (25/12) Ca.
    """
    d, d_range, th_range, _ = _steady(0.02, 4, 3.0, EB, settle=1.0)
    assert abs(d / (25.0 / 12.0 * 0.02) - 1) <= 0.03
    assert d_range <= 0.01 and th_range <= 0.5


@pytest.mark.slow
@pytest.mark.parametrize("ca", [0.2, 0.5])
def test_mesh_agreement_and_volume(ca):
    """D at nsub 2 and 3 within 3 %; volume error ≤ 1e-3 over 20 strain units."""
    s2 = run_shear(ca, nsub=2, strain=20.0)
    s3 = run_shear(ca, nsub=3, strain=20.0)
    assert abs(s2["D"] / s3["D"] - 1) <= 0.03
    for s in (s2, s3):
        assert abs(s["volume_error"]) <= 1e-3
        assert s["D_drift"] < 1e-2
