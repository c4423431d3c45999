"""Single-layer quadrature: exact results on the sphere, rules, kernel = NumPy reference."""
import numpy as np
import pytest

from bie import greens, mesh
from bie import quadrature as Q


@pytest.mark.parametrize("order,deg", [(1, 1), (2, 2), (4, 4), (5, 5)])
def test_dunavant_exact_to_its_degree(order, deg):
    bary, w = Q.dunavant(order)
    assert abs(w.sum() - 1.0) < 1e-14
    # ∫_T ξ^p η^q over the reference triangle = p! q! / (p + q + 2)!; area 1/2
    from math import factorial
    for p in range(deg + 1):
        for q in range(deg + 1 - p):
            exact = factorial(p) * factorial(q) / factorial(p + q + 2) / 0.5
            got = (w * bary[:, 1] ** p * bary[:, 2] ** q).sum()
            assert abs(got - exact) < 1e-12, (p, q)
    # and not exact one degree higher (so the test could fail)
    p = deg + 1
    exact = factorial(p) / factorial(p + 2) / 0.5
    assert abs((w * bary[:, 1] ** p).sum() - exact) > 1e-8


def _uniform_error(nsub, order=2):
    m = mesh.icosphere(nsub)
    sl = Q.SingleLayer(greens.free_space(), Q.QuadratureOptions(order=order))
    f = np.tile([0.3, -1.0, 0.5], (m.n_nodes, 1))
    u = sl.velocity(m.x, m.faces, f)
    exact = 2.0 / 3.0 * f[0]
    return np.linalg.norm(u - exact, axis=1).max() / np.linalg.norm(exact)


def test_uniform_traction_stokes_law():
    """u = 2a f/(3μ) on every node: ≤ 2 % at nsub 2, ≤ 0.5 % at nsub 3, second order."""
    e1, e2, e3 = (_uniform_error(n) for n in (1, 2, 3))
    assert e2 <= 0.02
    assert e3 <= 0.005
    rates = np.log2([e1 / e2, e2 / e3])
    assert np.all(rates > 1.8), rates


@pytest.mark.parametrize("green", [greens.free_space(), greens.blake(-1.5), greens.blake(-3.0)],
                         ids=["free", "blake_h1.5", "blake_h3"])
def test_uniform_normal_traction_gives_no_flow(green):
    """Sphere centred at height h above the wall (wall at y = −h, centre at 0).

    The exact velocity is zero; the discretisation error converges at second order
    (measured 5.2e-3, 7.9e-4, 1.6e-4 at nsub 1, 2, 3: rates 2.7, 2.3).
    """
    err = []
    for nsub in (1, 2, 3):
        m = mesh.icosphere(nsub)
        n = mesh.node_normals(m.x, m.faces)
        err.append(np.abs(Q.SingleLayer(green).velocity(m.x, m.faces, n)).max())
    assert err[2] <= 2e-4
    rates = np.log2(np.array(err[:-1]) / np.array(err[1:]))
    assert np.all(rates > 1.8), rates


def _surface_case(green, nsub=1):
    m = mesh.icosphere(nsub)
    rng = np.random.default_rng(5)
    x = m.x * [1.2, 0.9, 1.0] + 0.02 * rng.normal(size=m.x.shape)
    f = rng.normal(size=x.shape)
    # targets: own nodes, points just off the surface (nearly singular), far points
    off = x[::5] * 1.06
    far = rng.uniform(-3, 3, (5, 3)) + [0, 4, 0]
    tg = np.concatenate([x, off, far])
    tn = np.concatenate([np.arange(len(x)), -np.ones(len(off) + len(far), int)])
    return x, m.faces, f, tg, tn


@pytest.mark.parametrize("green", [greens.free_space(), greens.blake(-1.15)],
                         ids=["free", "blake_near_wall"])
@pytest.mark.parametrize("order", [1, 4])
def test_kernel_matches_numpy_reference(green, order):
    opts = Q.QuadratureOptions(order=order, duffy_n=3, near=2.0, max_level=3)
    x, faces, f, tg, tn = _surface_case(green)
    got = Q.SingleLayer(green, opts).velocity(x, faces, f, targets=tg, target_nodes=tn)
    ref = Q.single_layer_reference(green, opts, x, faces, f, tg, tn)
    assert np.abs(got - ref).max() <= 1e-12 * np.abs(ref).max()


def test_duffy_converges_on_singular_triangle():
    """Vertex-singular integral over one flat triangle: Duffy error falls fast with n."""
    x = np.array([[0.0, 0, 0], [1.0, 0.1, 0], [0.2, 0.9, 0.1]])
    faces = np.array([[0, 1, 2]])
    f = np.array([[1.0, 0.2, -0.3], [0.5, 1.0, 0.0], [-0.2, 0.4, 1.0]])
    vals = []
    for n in (2, 4, 8, 24):
        sl = Q.SingleLayer(greens.free_space(), Q.QuadratureOptions(duffy_n=n))
        vals.append(sl.velocity(x, faces, f, targets=x[:1], target_nodes=np.array([0]))[0])
    ref = vals[-1]
    errs = [np.linalg.norm(v - ref) / np.linalg.norm(ref) for v in vals[:-1]]
    # exponential convergence: the gain grows with every doubling of n
    assert errs[0] < 0.05 and errs[1] < errs[0] / 50 and errs[2] < errs[1] / 1000


def test_adaptive_subdivision_nearly_singular():
    """A target 0.02 above a triangle of size 1: subdivision reaches the converged value."""
    x = np.array([[0.0, 0, 0], [1.0, 0, 0], [0.0, 1.0, 0]])
    faces = np.array([[0, 1, 2]])
    f = np.tile([0.0, 0.0, 1.0], (3, 1))
    tg = np.array([[0.3, 0.3, 0.02]])
    fine = Q.SingleLayer(greens.free_space(), Q.QuadratureOptions(order=5, max_level=12))
    ref = fine.velocity(x, faces, f, targets=tg)[0]
    plain = Q.SingleLayer(greens.free_space(), Q.QuadratureOptions(order=2, max_level=0))
    adapt = Q.SingleLayer(greens.free_space(), Q.QuadratureOptions(order=2, max_level=8))
    e_plain = np.linalg.norm(plain.velocity(x, faces, f, targets=tg)[0] - ref)
    e_adapt = np.linalg.norm(adapt.velocity(x, faces, f, targets=tg)[0] - ref)
    assert e_plain / np.linalg.norm(ref) > 0.05       # the fixed rule alone is poor here
    assert e_adapt / np.linalg.norm(ref) < 2e-3


def test_bad_options_rejected():
    with pytest.raises(ValueError):
        Q.QuadratureOptions(order=3)
    with pytest.raises(ValueError):
        Q.QuadratureOptions(near=0.0)
