"""Hinge bending energy: exact gradient, zero at rest, rigid motions, kernel = reference."""
import numpy as np
import pytest

from bie import mesh
from bie.bending import HINGE_FACTOR, DihedralBending, dihedral_angles, hinges
from bie.capsule import Capsule
from bie.membrane import Membrane


def _perturbed(nsub=1, seed=0, amp=0.05):
    m = mesh.icosphere(nsub)
    rng = np.random.default_rng(seed)
    return m, m.x * [1.3, 0.8, 1.0] + amp * rng.normal(size=m.x.shape)


def _fd_gradient(energy, x, eps=1e-6):
    g = np.zeros_like(x)
    for i in range(x.shape[0]):
        for d in range(3):
            xp, xm = x.copy(), x.copy()
            xp[i, d] += eps
            xm[i, d] -= eps
            g[i, d] = (energy(xp) - energy(xm)) / (2 * eps)
    return g


def test_hinges_cover_every_edge_once():
    m = mesh.icosphere(2)
    h = hinges(m.faces)
    assert len(h) == 3 * len(m.faces) // 2
    assert np.all(h[:, 0] < h[:, 1])
    with pytest.raises(ValueError, match="not closed"):
        hinges(m.faces[1:])


def test_bending_forces_are_minus_energy_gradient():
    m, x = _perturbed()
    b = DihedralBending(m, 0.7)
    f, _ = b.forces(x)
    g = _fd_gradient(b.energy, x)
    assert np.abs(f + g).max() <= 1e-6 * np.abs(f).max()


def test_membrane_forces_are_minus_gradient_of_the_sum():
    m, x = _perturbed(seed=3)
    mem = Membrane(m, ca=0.5, bending=0.05)
    f, _ = mem.forces(x)
    g = _fd_gradient(mem.energy, x)
    assert np.abs(f + g).max() <= 1e-6 * np.abs(f).max()
    # the bending part is really there: E_b > 0 and it changes the forces
    f0, _ = Membrane(m, ca=0.5).forces(x)
    assert np.abs(f - f0).max() > 1e-3 * np.abs(f0).max()


def test_zero_at_rest_and_under_rigid_motion():
    m = mesh.icosphere(3)
    b = DihedralBending(m, 2.0)
    f, e = b.forces(m.x)
    assert abs(e) < 1e-12 and np.abs(f).max() < 1e-11
    th = 0.9
    rot = np.array([[1, 0, 0], [0, np.cos(th), -np.sin(th)], [0, np.sin(th), np.cos(th)]])
    f, e = b.forces(m.x @ rot.T + [0.3, -1.0, 2.0])
    assert abs(e) < 1e-12 and np.abs(f).max() < 1e-11


def test_scale_invariance_of_the_hinge_energy():
    """The dihedral angles do not change under uniform scaling: E_b(λx) = E_b(x)."""
    m, x = _perturbed(nsub=2, seed=1, amp=0.02)
    b = DihedralBending(m, 1.0)
    assert b.energy(1.7 * x) == pytest.approx(b.energy(x), rel=1e-12)


def test_numba_kernel_matches_reference():
    m, x = _perturbed(nsub=3, seed=4, amp=0.02)
    b = DihedralBending(m, 3.3)
    f, e = b.forces(x)
    fr, er = b.forces_reference(x)
    assert np.abs(f - fr).max() <= 1e-12 * np.abs(fr).max()
    assert abs(e - er) <= 1e-12 * abs(er)


def test_sphere_energy_from_flat_is_helfrich():
    """E_b of the sphere against a flat rest state → 8πκ_B (Helfrich) within the mesh's 1 %."""
    for nsub in (3, 4):
        m = mesh.icosphere(nsub)
        b = DihedralBending(m, 1.0)
        b.theta0[:] = 0.0
        assert b.energy(m.x) == pytest.approx(8 * np.pi, rel=0.015)
    # the convex sphere has positive hinge angles (outward normals)
    assert np.all(dihedral_angles(m.x, b.hinges) > 0)
    assert HINGE_FACTOR == pytest.approx(2 * np.sqrt(3))


def test_bending_resists_a_bump():
    """Pushing one node outward: the bending force pulls it back in."""
    m = mesh.icosphere(2)
    x = m.x.copy()
    x[0] *= 1.05
    f, e = DihedralBending(m, 1.0).forces(x)
    assert e > 0 and np.dot(f[0], m.x[0]) < 0
    assert abs(f.sum(axis=0)).max() < 1e-12          # no net force
    assert abs(np.cross(x, f).sum(axis=0)).max() < 1e-12  # no net torque


def test_capsule_bending_and_stable_time():
    c0 = Capsule.sphere(2, 0.2)
    c1 = Capsule.sphere(2, 0.2, bending=0.5)
    assert c1.membrane.bend.kappa == pytest.approx(0.5 / 0.2)   # κ_B = E_b G a², G = 1/Ca
    assert c0.membrane.bend is None
    # a stiff bending modulus shortens the explicit stability time (h² / E_b < 1)
    assert c1.stable_time() < c0.stable_time()
    assert Capsule.sphere(2, 0.2, bending=1e-4).stable_time() == c0.stable_time()
    with pytest.raises(ValueError, match="E_b"):
        Capsule.sphere(1, 0.2, bending=-1.0)
