"""The tabulated remainder of the slit's Green's function for one capsule (bie.slit.remainder_table)."""
import numpy as np
import pytest

from bie import _kernels as K
from bie.slit import _kernels as KS
from bie.capsule import Capsule
from bie.errors import GeometryError
from bie.flows import SimpleShear
from bie.scenes.base import Scene
from bie.slit import PeriodicSlit
from bie.slit.chebyshev import first_kind_points, first_kind_weights
from bie.slit.remainder_table import RemainderTable, TabulatedSlit

HH = 2 / 0.197          # the paper's slit
L = 1.5 * HH            # a box wide enough for one capsule's images (smaller than migrate's 2H)
RHO = 42 / (L * L * HH)  # one nsub-1 capsule's node density: the long-cutoff, coarse-grid α


# ------------------------------------------------------------ kernels vs NumPy
def _basis_np(x, nodes):
    """Lagrange polynomials of ``nodes`` at x from their product definition."""
    out = np.ones((x.size, nodes.size))
    for a in range(nodes.size):
        for b in range(nodes.size):
            if b != a:
                out[:, a] *= (x - nodes[b]) / (nodes[a] - nodes[b])
    return out


@pytest.mark.parametrize("p", [2, 5, 6])
def test_cheb_basis_is_the_lagrange_basis(p):
    nodes = first_kind_points(p, -1.3, 2.1)
    x = np.concatenate([np.random.default_rng(p).uniform(-1.3, 2.1, 20), nodes[[0, -1]]])
    out = np.empty((x.size, p))
    KS.cheb_basis(x, nodes, first_kind_weights(p), out)
    np.testing.assert_allclose(out, _basis_np(x, nodes), atol=1e-12)
    np.testing.assert_array_equal(out[-2:], np.eye(p)[[0, -1]])     # exact at a node
    # and interpolates a polynomial of degree p − 1 exactly
    poly = np.polynomial.Polynomial(np.arange(1.0, p + 1))
    np.testing.assert_allclose(out @ poly(nodes), poly(x), rtol=1e-11)


def test_table_kernels_match_einsum():
    rng = np.random.default_rng(3)
    p, n, m = 4, 30, 17
    bs = [rng.standard_normal((n, p)) for _ in range(3)]
    bt = [rng.standard_normal((m, p)) for _ in range(3)]
    f = rng.standard_normal((n, 3))
    mat = rng.standard_normal((3 * p ** 3, 3 * p ** 3))
    mom = np.empty(3 * p ** 3)
    KS.table_moments(*bs, f, mom)
    ref = np.einsum("nd,ne,nf,nj->defj", *bs, f).ravel()
    np.testing.assert_allclose(mom, ref, rtol=1e-12, atol=1e-12)
    v = np.empty(3 * p ** 3)
    KS.matvec(mat, mom, v)
    np.testing.assert_allclose(v, mat @ mom, rtol=1e-12, atol=1e-10)
    out = np.empty((m, 3))
    KS.table_evaluate(*bt, v, out)
    np.testing.assert_allclose(out, np.einsum("na,nb,nc,abci->ni", *bt, v.reshape(p, p, p, 3)),
                               rtol=1e-12, atol=1e-10)
    full = np.empty((m, 3))
    KS.table_apply(*bs, f, mat, *bt, full)
    np.testing.assert_allclose(full, out, rtol=1e-12, atol=1e-10)


# ------------------------------------------------------------ the table against the GGEM
@pytest.fixture(scope="module")
def tight():
    return PeriodicSlit(L, HH, L, tol=1e-8, density=RHO)


def _remainder(g, xt, xs):
    """T(x_t, x_s) = G_slit − S − I_0 − I_H pair by pair (3×3 each), straight from the GGEM."""
    out = np.empty((len(xt), 3, 3))
    for q in range(len(xt)):
        same = bool(np.all(xt[q] == xs[q]))
        own = np.array([0 if same else -1])
        for j in range(3):
            f = np.zeros((1, 3))
            f[0, j] = 1.0
            u = g.point_forces(xt[q:q + 1], xs[q:q + 1], f, own)[0]
            s = np.zeros((1, 3))
            K.stokeslet_point_forces(xt[q:q + 1], own, xs[q:q + 1], f, s)
            u = u - s[0]
            for wall in (0.0, g.h):
                b = np.zeros((1, 3))
                K.blake_image_point_forces(wall, xt[q:q + 1], xs[q:q + 1], f, b)
                u -= b[0]
            out[q, :, j] = u
    return out


def test_remainder_table_converges_to_the_ggem(tight):
    """Random pairs in a box reaching down to 0.1 from the wall (and coincident ones):
    the interpolant converges spectrally with the degree, to < 1e-6 of max |T| at 6."""
    rng = np.random.default_rng(1)
    half, ylo, yhi, c = 1.6, 0.1, 3.3, (L / 2 + 0.3, L / 2 - 0.2)
    m = 12
    pts = [np.stack([c[0] + rng.uniform(-half, half, m), rng.uniform(ylo, yhi, m),
                     c[1] + rng.uniform(-half, half, m)], 1) for _ in range(2)]
    xt, xs = pts
    xs[:3] = xt[:3]                               # T at x = x′ (the regular self-part)
    ref = _remainder(tight, xt, xs)
    errs = {}
    for p in (4, 6):
        tab = RemainderTable(tight, half, ylo, yhi, p)
        u = np.empty_like(ref)
        for j in range(3):
            f = np.zeros((1, 3))
            f[0, j] = 1.0
            for q in range(m):
                u[q, :, j] = tab.apply(xt[q:q + 1], xs[q:q + 1], f, c)[0]
        errs[p] = np.abs(u - ref).max() / np.abs(ref).max()
    assert errs[6] < 1e-6
    assert errs[6] < errs[4] / 50


def _capsule(y0, nsub=1, ca=0.2):
    cap = Capsule.sphere(nsub, ca, (L / 2, y0, L / 2))
    c = cap.x.mean(axis=0)
    return cap, [c + (cap.x - c) * [1.15, 0.9, 1.0]]     # deformed: membrane forces ≠ 0


@pytest.mark.parametrize("y0", [1.2, 4.0])
def test_one_capsule_velocity_matches_the_ggem(tight, y0):
    """The capsule's velocity through the table equals the GGEM scene's (both at tol 1e-6)
    to well within that tolerance of a tol-1e-8 GGEM reference."""
    cap, x = _capsule(y0)
    flow = SimpleShear()
    ref = Scene([cap], flow, tight).velocities(x)[0] - flow.velocity(x[0])
    tab = TabulatedSlit(L, HH, L, tol=1e-6, density=RHO)
    u = Scene([cap], flow, tab).velocities(x)[0] - flow.velocity(x[0])
    assert tab.builds == 1
    assert np.abs(u - ref).max() <= 1e-6 * np.abs(ref).max()


def test_the_table_is_rebuilt_when_a_node_leaves_it(tight):
    cap, x = _capsule(2.0)
    flow = SimpleShear()
    tab = TabulatedSlit(L, HH, L, tol=1e-6, density=RHO)
    scene = Scene([cap], flow, tab)
    scene.velocities(x)
    scene.velocities([x[0] + [5.0, 0.1, -3.0]])          # the box moves with the capsule
    assert tab.builds == 1
    c = x[0].mean(axis=0)
    moved = [x[0] + [2.5, 0.8, 1.0]]                     # a node above the box's heights
    moved2 = [c + (x[0] - c) * [1.5, 1.0, 1.0] + [1.0, 0.0, 0.0]]    # the capsule outgrows it
    u = scene.velocities(moved)[0] - flow.velocity(moved[0])
    assert tab.builds == 2
    ref = Scene([cap], flow, tight).velocities(moved)[0] - flow.velocity(moved[0])
    assert np.abs(u - ref).max() <= 1e-6 * np.abs(ref).max()
    scene.velocities(moved2)
    assert tab.builds == 3


def test_several_capsules_take_the_ggem_sum():
    a = Capsule.sphere(1, 0.2, (L / 2, 2.0, L / 2))
    b = Capsule.sphere(1, 0.2, (L / 2 + 3.0, 5.0, L / 2))
    cb = b.x.mean(axis=0)
    xs = [a.x, cb + (b.x - cb) * [1.1, 0.9, 1.0]]
    tab = TabulatedSlit(L, HH, L, tol=1e-5)
    plain = PeriodicSlit(L, HH, L, tol=1e-5)
    u = Scene([a, b], SimpleShear(), tab).velocities(xs)
    v = Scene([a, b], SimpleShear(), plain).velocities(xs)
    assert tab.builds == 0
    for p, q in zip(u, v):
        np.testing.assert_array_equal(p, q)


def test_bad_settings_and_a_capsule_through_a_wall_are_named(tight):
    with pytest.raises(ValueError, match="degree"):
        RemainderTable(tight, 1.5, 0.5, 3.0, degree=1)
    with pytest.raises(ValueError, match="half-width"):
        RemainderTable(tight, 0.6 * L, 0.5, 3.0)
    with pytest.raises(ValueError, match="inside the slit"):
        RemainderTable(tight, 1.5, -0.1, 3.0)
    with pytest.raises(ValueError, match="margin"):
        TabulatedSlit(L, HH, L, tol=1e-4, margin=0.0)
    with pytest.raises(ValueError, match="table degree 5 is too coarse for tol 1e-08"):
        TabulatedSlit(L, HH, L, tol=1e-8, density=RHO, degree=5)
    assert TabulatedSlit(L, HH, L, tol=1e-4, density=RHO).degree == 5
    cap, x = _capsule(1.2)
    with pytest.raises(GeometryError, match="outside the slit"):
        Scene([cap], SimpleShear(), TabulatedSlit(L, HH, L, tol=1e-4)).velocities(
            [x[0] - [0.0, 0.5, 0.0]])
