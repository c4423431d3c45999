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
