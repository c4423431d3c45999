"""Time integrators: order of accuracy, the RKC coefficients and stability intervals."""
import numpy as np
import pytest

from bie import schemes as S


def _nonlinear(x):
    return np.array([-x[0] ** 2 + np.sin(x[1]), -0.5 * x[1] + 0.3 * x[0] * x[1]])


def _solve(name, n, t=1.0):
    x = np.array([1.0, 1.0])
    for _ in range(n):
        x = S.get(name)(_nonlinear, x, t / n)
    return x


@pytest.mark.parametrize("name", sorted(S.SCHEMES))
def test_each_scheme_converges_at_its_order(name):
    """Errors against a fine rk3 solution fall by 2^order when dt halves."""
    exact = _solve("rk3", 4096)
    e = [np.linalg.norm(_solve(name, n) - exact) for n in (16, 32, 64)]
    rates = np.log2(np.array(e[:-1]) / np.array(e[1:]))
    assert rates == pytest.approx([S.ORDER[name]] * 2, abs=0.25)


@pytest.mark.parametrize("s", [2, 3, 4, 5, 8])
def test_rkc_step_on_a_linear_equation_is_its_chebyshev_polynomial(s):
    """One step of the recurrence on dx/dt = λx multiplies by a_s + b_s T_s(w0 + w1 z)."""
    c = S.rkc_coefficients(s)
    step = S.rkc(s)
    for z in (-0.3, -1.0, -0.5 * c["beta"], -0.99 * c["beta"], 0.2):
        lam = np.array([z, 2 * z])
        got = step(lambda x: lam * x, np.ones(2), 1.0)
        # plain-NumPy reference: the Chebyshev series itself
        t = np.polynomial.chebyshev.Chebyshev.basis(s)
        want = c["a"][s] + c["b"][s] * t(c["w0"] + c["w1"] * lam)
        assert got == pytest.approx(want, rel=1e-12, abs=1e-14)
        assert got[0] == pytest.approx(S.rkc_amplification(s, z), rel=1e-12, abs=1e-14)


@pytest.mark.parametrize("s", [3, 4, 5])
def test_rkc_interval_grows_as_s_squared_and_bounds_the_factor(s):
    c = S.rkc_coefficients(s)
    eps = S.RKC_DAMPING
    assert c["beta"] == pytest.approx(2 / 3 * (s * s - 1) * (1 - 2 * eps / 15), rel=5e-3)
    z = np.linspace(-c["beta"], 0.0, 4001)
    assert np.abs(S.rkc_amplification(s, z)).max() <= 1.0 + 1e-12
    # damped: away from z = 0 the factor stays below 1 − ε/3 + O(ε²) ≈ 0.95 (Verwer 1996),
    # so stiff modes decay instead of ringing at |P| = 1 as undamped Chebyshev would
    inner = z[(z < -0.5) & (z > -0.98 * c["beta"])]
    assert np.abs(S.rkc_amplification(s, inner)).max() < 0.97
    assert S.STABILITY[f"rkc{s}"] == c["beta"]


def test_rkc4_is_stable_on_a_stiff_decay_where_heun_blows_up():
    """dx/dt = −Λx with Λ up to 400: dt = 0.95 β_4/400 damps for rkc4 and explodes for rk2."""
    lam = np.linspace(1.0, 400.0, 50)
    dt = 0.95 * S.STABILITY["rkc4"] / lam.max()
    x = y = np.ones_like(lam)
    for _ in range(40):
        x = S.get("rkc4")(lambda v: -lam * v, x, dt)
        y = S.get("rk2")(lambda v: -lam * v, y, dt)
    assert np.abs(x).max() < 1.0
    assert np.abs(y).max() > 1e6


def test_step_scale_is_the_ratio_of_the_intervals():
    assert S.STEP_SCALE["rk2"] == 1.0 and S.STEP_SCALE["euler"] == 1.0
    # Heun's and RK3's real intervals: |1 + z + z²/2| = 1 at z = −2, |Σ z^k/k!, k ≤ 3| at −2.51
    assert abs(1 - 2 + 2) == 1
    z = -S.STABILITY["rk3"]
    assert abs(1 + z + z * z / 2 + z ** 3 / 6) == pytest.approx(1.0, abs=1e-12)
    for s in (3, 4, 5):
        assert S.STEP_SCALE[f"rkc{s}"] == pytest.approx(S.STABILITY[f"rkc{s}"] / 2)
        assert S.STAGES[f"rkc{s}"] == s


def test_unknown_scheme_and_too_few_stages_are_refused():
    with pytest.raises(ValueError, match="unknown scheme 'rk9'"):
        S.get("rk9")
    with pytest.raises(ValueError, match="s >= 2"):
        S.rkc_coefficients(1)


@pytest.mark.parametrize("s", [3, 4, 5])
def test_the_stage_times_are_the_schemes_abscissae(s):
    """Heun's stages at 0 and 1, Shu–Osher's at 0, 1 and 1/2; an RKC method's c_j =
    T_s'(w0) T_j''(w0) / (T_s''(w0) T_j'(w0)) for j ≥ 2 and c_1 = c_2 / T_2'(w0)
    (Sommeijer, Shampine & Verwer 1997), evaluated in order Y_0, ..., Y_{s−1}."""
    from numpy.polynomial import chebyshev as C

    assert S.STAGE_TIMES["rk2"] == (0.0, 1.0) and S.STAGE_TIMES["rk3"] == (0.0, 1.0, 0.5)
    assert S.STAGE_TIMES["euler"] == (0.0,)
    w0 = S.rkc_coefficients(s)["w0"]
    d1 = lambda j: C.chebval(w0, C.chebder([0.0] * j + [1.0]))        # noqa: E731
    d2 = lambda j: C.chebval(w0, C.chebder([0.0] * j + [1.0], 2))     # noqa: E731
    c = [d1(s) * d2(j) / (d2(s) * d1(j)) for j in range(2, s)]
    want = [0.0, c[0] / d1(2), *c]
    assert np.allclose(S.STAGE_TIMES[f"rkc{s}"], want, rtol=1e-12, atol=0)
