"""Stokeslet and Blake tensor: exact properties, and numba kernel = NumPy reference."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bie import greens

coord = st.floats(-3.0, 3.0)
height = st.floats(0.2, 4.0)


def _pt(x, h, z):
    return np.array([x, h, z])


def _rel(a, b):
    return np.abs(a - b).max() / np.abs(b).max()


@settings(max_examples=50, deadline=None)
@given(coord, coord, coord)
def test_stokeslet_symmetric_and_even(x, y, z):
    r = np.array([x, y, z])
    if np.linalg.norm(r) < 1e-3:
        return
    s = greens.stokeslet_tensor(r)
    assert np.allclose(s, s.T, rtol=0, atol=1e-14 * np.abs(s).max())
    assert np.allclose(s, greens.stokeslet_tensor(-r), rtol=1e-15)


@settings(max_examples=50, deadline=None)
@given(coord, height, coord, coord, height, coord)
def test_blake_reciprocity(x1, y1, z1, x2, y2, z2):
    a, b = _pt(x1, y1, z1), _pt(x2, y2, z2)
    if np.linalg.norm(a - b) < 1e-2:
        return
    gab = greens.blake_tensor(a, b)
    gba = greens.blake_tensor(b, a)
    assert np.abs(gab - gba.T).max() <= 1e-12 * np.abs(gab).max()


@settings(max_examples=50, deadline=None)
@given(coord, coord, coord, height, coord)
def test_blake_no_slip_on_wall(x, z, xs, h, zs):
    g = greens.blake_tensor(_pt(x, 0.0, z), _pt(xs, h, zs))
    scale = np.abs(greens.stokeslet_tensor(_pt(x - xs, -h, z - zs))).max()
    assert np.abs(g).max() <= 1e-12 * scale


def test_blake_no_slip_shifted_wall():
    g = greens.blake_tensor(np.array([0.3, 2.0, -0.1]), np.array([0.0, 3.1, 0.2]), wall=2.0)
    assert np.abs(g).max() <= 1e-13


def _divergence(fun, x0, eps=1e-5):
    """∂G_ij/∂x0_i by central differences, shape (3,) over j."""
    div = np.zeros(3)
    for i in range(3):
        d = np.zeros(3)
        d[i] = eps
        div += (fun(x0 + d)[i] - fun(x0 - d)[i]) / (2 * eps)
    return div


@pytest.mark.parametrize("kind", ["free", "blake"])
def test_divergence_free(kind):
    rng = np.random.default_rng(3)
    for _ in range(20):
        xs = np.array([rng.uniform(-1, 1), rng.uniform(0.5, 3), rng.uniform(-1, 1)])
        x0 = np.array([rng.uniform(-2, 2), rng.uniform(0.3, 4), rng.uniform(-2, 2)])
        if np.linalg.norm(x0 - xs) < 0.3:
            continue
        if kind == "free":
            fun = lambda p: greens.stokeslet_tensor(p - xs)  # noqa: E731
        else:
            fun = lambda p: greens.blake_tensor(p, xs)  # noqa: E731
        scale = np.abs(fun(x0)).max() / np.linalg.norm(x0 - xs)
        assert np.abs(_divergence(fun, x0)).max() <= 1e-7 * scale


@pytest.mark.parametrize("h", [0.7, 1.0, 2.5, 10.0])
def test_self_image_lorentz(h):
    """h·(G − S) at the source = diag(−3/4, −3/2, −3/4): Lorentz's wall mobilities."""
    xs = np.array([0.2, h, -0.4])
    img = greens.blake_image_tensor(xs, xs)
    assert np.allclose(h * img, np.diag([-0.75, -1.5, -0.75]), rtol=0, atol=1e-13)


def test_sphere_mobility_near_a_wall():
    """A sphere (a = 0.5, h = 1.5) under uniform traction, through the kernel and quadrature.

    The area-mean velocity with the Blake kernel over the one in free space (same
    mesh, so the discretisation error cancels) against the wall series to O(λ³),
    λ = a/h: parallel 1 − 9λ/16 + λ³/8 (Faxén), normal 1 − 9λ/8 + λ³/2 (Lorentz,
    Brenner).  Measured at nsub 3: 2e-5 and 7e-5 off; nsub 2 is 7e-4 and 1.2e-3 off.
    """
    from bie import mesh
    from bie.quadrature import SingleLayer

    a, h = 0.5, 1.5
    lam = a / h
    m = mesh.icosphere(3, radius=a, center=(0.0, h, 0.0))
    w = mesh.node_areas(m.x, m.faces)
    series = {0: 1 - 9 * lam / 16 + lam**3 / 8, 1: 1 - 9 * lam / 8 + lam**3 / 2}
    for d, exact in series.items():
        f = np.zeros_like(m.x)
        f[:, d] = 1.0
        uw = SingleLayer(greens.blake(0.0)).velocity(m.x, m.faces, f)[:, d]
        uf = SingleLayer(greens.free_space()).velocity(m.x, m.faces, f)[:, d]
        assert abs((w * uw).sum() / (w * uf).sum() - exact) <= 3e-4


@pytest.mark.parametrize("green", [greens.free_space(), greens.blake(0.0), greens.blake(-0.7)],
                         ids=["free", "blake0", "blake-0.7"])
def test_numba_kernel_matches_reference(green):
    rng = np.random.default_rng(7)
    n = 400
    xs = rng.uniform([-2, 0.1, -2], [2, 3, 2], (n, 3))
    x0 = rng.uniform([-2, 0.0, -2], [2, 3, 2], (n, 3))
    f = rng.normal(size=(n, 3))
    got = green.dot(x0, xs, f)
    ref = np.einsum("pij,pj->pi", green.tensor(x0, xs), f)
    scale = np.linalg.norm(ref, axis=1).max()
    assert np.abs(got - ref).max() <= 1e-12 * scale


def test_point_forces_sum():
    rng = np.random.default_rng(1)
    src = rng.uniform([-1, 1, -1], [1, 2, 1], (30, 3))
    tgt = rng.uniform([-1, 2.5, -1], [1, 4, 1], (10, 3))
    f = rng.normal(size=(30, 3))
    g = greens.blake(0.0)
    got = g.point_forces(tgt, src, f)
    ref = np.einsum("tsij,sj->ti", g.tensor(tgt[:, None], src[None]), f)
    assert np.abs(got - ref).max() <= 1e-12 * np.abs(ref).max()


def test_quadrature_takes_any_green_through_the_interface():
    """A Green's function defined outside the package plugs into SingleLayer and Scene.

    ``NumpyWall`` implements only the interface (regular part by the fixed rule from
    its NumPy reference); with the adaptive rule switched off (max_level 0) the
    package's Blake kernel must give the same numbers: the driver never asks
    which Green's function it has.
    """
    from bie import mesh
    from bie.capsule import Capsule
    from bie.flows import SimpleShear
    from bie.quadrature import QuadratureOptions, SingleLayer
    from bie.scenes.base import Scene

    class NumpyWall(greens.Green):
        name = "numpy-wall"

        def add_regular(self, rule, targets, out):
            img = greens.blake_image_np(targets[:, None, :], rule.qx[None], rule.qf[None], 0.0)
            out += img.sum(axis=1)

        def point_forces(self, targets, sources, forces):
            return np.einsum("tsij,sj->ti",
                             greens.blake_tensor(targets[:, None], sources[None]), forces)

    opts = QuadratureOptions(max_level=0)
    m = mesh.icosphere(1, center=(0.0, 1.4, 0.0))
    f = np.random.default_rng(2).normal(size=m.x.shape)
    ref = SingleLayer(greens.blake(0.0), opts).velocity(m.x, m.faces, f)
    got = SingleLayer(NumpyWall(), opts).velocity(m.x, m.faces, f)
    assert np.abs(got - ref).max() <= 1e-12 * np.abs(ref).max()
    caps = [Capsule.sphere(1, 0.2, (0, 1.3, 0)), Capsule.sphere(1, 0.2, (3.5, 2.0, 0))]
    xs = [c.x for c in caps]
    u_ref = Scene(caps, SimpleShear(), greens.blake(0.0), opts).velocities(xs)
    u_got = Scene(caps, SimpleShear(), NumpyWall(), opts).velocities(xs)
    for a, b in zip(u_got, u_ref):
        assert np.abs(a - b).max() <= 1e-12 * np.abs(b).max()


def test_point_force_kernels_match_references():
    """stokeslet_point_forces (with its own-source skip) and blake_image_point_forces
    against the NumPy tensors."""
    from bie import _kernels as K

    rng = np.random.default_rng(3)
    src = rng.uniform([-1, 0.5, -1], [1, 2, 1], (25, 3))
    f = rng.normal(size=(25, 3))
    skip = np.arange(25)
    out = np.empty_like(src)
    K.stokeslet_point_forces(src, skip, src, f, out)
    r = src[:, None] - src[None]
    r[np.arange(25), np.arange(25)] = 1.0            # placeholder, its term is dropped
    s = greens.stokeslet_tensor(r)
    s[np.arange(25), np.arange(25)] = 0.0
    ref = np.einsum("tsij,sj->ti", s, f)
    assert np.abs(out - ref).max() <= 1e-12 * np.abs(ref).max()
    K.blake_image_point_forces(-0.3, src, src, f, out)
    ref = np.einsum("tsij,sj->ti", greens.blake_image_tensor(src[:, None], src[None], -0.3), f)
    assert np.abs(out - ref).max() <= 1e-12 * np.abs(ref).max()
