"""Neo-Hookean membrane: exact gradient, rest state, inflation, kernel = reference."""
import numpy as np
import pytest

from bie import mesh
from bie.membrane import NeoHookean


def _perturbed(nsub=2, seed=0, amp=0.05):
    m = mesh.icosphere(nsub)
    rng = np.random.default_rng(seed)
    return m, m.x * [1.3, 0.8, 1.0] + amp * rng.normal(size=m.x.shape)


def test_forces_are_minus_energy_gradient():
    m, x = _perturbed(nsub=1)
    mem = NeoHookean(m, 2.0)
    f, _ = mem.forces(x)
    eps = 1e-6
    grad = np.zeros_like(x)
    for i in range(x.shape[0]):
        for d in range(3):
            xp, xm = x.copy(), x.copy()
            xp[i, d] += eps
            xm[i, d] -= eps
            grad[i, d] = (mem.energy(xp) - mem.energy(xm)) / (2 * eps)
    assert np.abs(f + grad).max() <= 1e-6 * np.abs(f).max()


def test_zero_force_and_energy_at_rest():
    m = mesh.icosphere(3)
    f, e = NeoHookean(m, 5.0).forces(m.x)
    assert abs(e) < 1e-12
    assert np.abs(f).max() < 1e-12


def test_rigid_motion_costs_nothing():
    m = mesh.icosphere(2)
    th = 0.7
    rot = np.array([[np.cos(th), -np.sin(th), 0], [np.sin(th), np.cos(th), 0], [0, 0, 1]])
    f, e = NeoHookean(m, 1.0).forces(m.x @ rot.T + [1.0, -2.0, 0.5])
    assert abs(e) < 1e-12 and np.abs(f).max() < 1e-12


def test_numba_kernel_matches_reference():
    m, x = _perturbed(nsub=3, seed=4, amp=0.02)
    mem = NeoHookean(m, 3.3)
    f, e = mem.forces(x)
    fr, er = mem.forces_reference(x)
    assert np.abs(f - fr).max() <= 1e-12 * np.abs(fr).max()
    assert abs(e - er) <= 1e-12 * abs(er)


@pytest.mark.parametrize("lam", [0.9, 1.05, 1.3])
def test_isotropic_inflation_tension(lam):
    """Sphere inflated by λ: in-plane Cauchy tension G(1 − λ⁻⁶) in every element."""
    m = mesh.icosphere(2)
    G = 0.7
    mem = NeoHookean(m, G)
    x = lam * m.x
    tau = mem.cauchy_tension(x)
    n = mesh.element_normals(x, m.faces)
    exact = G * (1.0 - lam ** -6)
    # τ = T (I − n nᵀ): isotropic in the tangent plane, nothing along n
    proj = np.eye(3) - n[:, :, None] * n[:, None, :]
    assert np.abs(tau - exact * proj).max() <= 1e-12 * max(abs(exact), 1.0)
    f, _ = mem.forces(x)
    radial = np.einsum("ij,ij->i", f, x / np.linalg.norm(x, axis=1)[:, None])
    if lam > 1:
        assert np.all(radial < 0)          # stretched membrane pulls inward
    else:
        assert np.all(radial > 0)          # compressed membrane pushes outward
    # Laplace: total |force| = (2T/R) × area, to discretisation accuracy
    laplace = 2 * exact / lam * mesh.area(x, m.faces)
    assert abs(np.abs(radial).sum() / abs(laplace) - 1) < 0.05


def test_linearised_area_modulus_is_3G():
    m = mesh.icosphere(1)
    G = 1.0
    eps = 1e-6
    tau = NeoHookean(m, G).cauchy_tension((1 + eps) * m.x)
    # isotropic tension T = K × (area strain 2ε)
    T = np.trace(tau[0]) / 2
    assert abs(T / (2 * eps) / (3 * G) - 1) < 1e-4


def test_bad_modulus():
    with pytest.raises(ValueError):
        NeoHookean.from_capillary_number(mesh.icosphere(1), 0.0)
