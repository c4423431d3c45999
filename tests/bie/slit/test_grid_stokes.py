"""Spectral slit Stokes solver: exact flows, manufactured solutions,
spectral convergence, physics checks and input validation."""
import numpy as np
import pytest
from scipy.integrate import quad

from bie.slit.chebyshev import lobatto_interpolation
from bie.slit.grid_stokes import SlitStokes


def _rel(a, b):
    return np.abs(a - b).max() / np.abs(b).max()


def _walls(u):
    """Wall rows (3, nx, nz) of a grid field (3, nx, ny+1, nz)."""
    return np.ascontiguousarray(u[:, :, 0, :]), np.ascontiguousarray(u[:, :, -1, :])


def _divergence(g, u):
    """∂x u + ∂y v + ∂z w: spectral in x and z, lobatto_diff in y."""
    kx, kz = g.kx[:, None, None], g.kz[None, None, :]
    dudx = np.fft.irfft2(1j * kx * np.fft.rfft2(u[0], axes=(0, 2)), s=(g.nx, g.nz), axes=(0, 2))
    dwdz = np.fft.irfft2(1j * kz * np.fft.rfft2(u[2], axes=(0, 2)), s=(g.nx, g.nz), axes=(0, 2))
    return dudx + dwdz + np.einsum("ij,xjz->xiz", g.D, u[1])


# ---------------------------------------------------------------- exact flows
def test_plane_couette():
    g = SlitStokes(3.0, 4.0, 2.0, 8, 10, 32)
    top = np.zeros(g.wall_shape)
    top[0] = 1.7
    u = g.solve(np.zeros(g.shape), u_top=top)
    exact = np.zeros(g.shape)
    exact[0] = 1.7 * g.y[None, :, None] / g.h
    assert np.abs(u - exact).max() <= 1e-12


def test_plane_poiseuille():
    g = SlitStokes(3.0, 4.0, 2.0, 8, 10, 32)
    f = np.zeros(g.shape)
    f[0] = 1.0
    u, p = g.solve(f, return_pressure=True)
    exact = np.zeros(g.shape)
    exact[0] = g.y[None, :, None] * (g.h - g.y[None, :, None]) / 2.0
    assert np.abs(u - exact).max() <= 1e-10
    assert np.abs(p).max() <= 1e-12


# ------------------------------------------------------- manufactured solutions
class _Exp:
    """g(y) = Re(c e^{s y}); g^(n)(y) = Re(c s^n e^{s y})."""

    def __init__(self, c, s):
        self.c, self.s = complex(c), complex(s)

    def __call__(self, y, n=0):
        return (self.c * self.s ** n * np.exp(self.s * y)).real

    def mean(self, h):
        return (self.c * (np.exp(self.s * h) - 1.0) / self.s).real / h


def _manufactured(g, modes, mean=None):
    """Exact (u, p, f) of −∇p + ∇²u = −f, ∇·u = 0 on the grid.

    Each mode (kx, kz, V, B, P), θ = kx x + kz z, k̂ = (kx, kz)/k, ê = (−k̂z, k̂x):
    v = V cos θ, in-plane u = A sin θ k̂ + B cos θ ê with A = −V'/k (divergence
    free), p = P sin θ, and f = ∇p − ∇²u written out by hand.  ``mean`` =
    (U0, W0, P0, V0): u0(y), w0(y), p0(y), uniform v0.
    """
    x, y, z = np.meshgrid(g.x, g.y, g.z, indexing="ij")
    u, f, p = np.zeros(g.shape), np.zeros(g.shape), np.zeros(g.shape[1:])
    for kx, kz, V, B, P in modes:
        k = np.hypot(kx, kz)
        hx, hz = kx / k, kz / k
        c, s = np.cos(kx * x + kz * z), np.sin(kx * x + kz * z)
        a, a2 = -V(y, 1) / k, -V(y, 3) / k
        u[0] += hx * a * s - hz * B(y) * c
        u[1] += V(y) * c
        u[2] += hz * a * s + hx * B(y) * c
        p += P(y) * s
        fa = k * P(y) * c - (a2 - k * k * a) * s
        fb = -(B(y, 2) - k * k * B(y)) * c
        f[0] += hx * fa - hz * fb
        f[1] += P(y, 1) * s - (V(y, 2) - k * k * V(y)) * c
        f[2] += hz * fa + hx * fb
    if mean is not None:
        u0, w0, p0, v0 = mean
        u[0] += u0(y)
        u[1] += v0
        u[2] += w0(y)
        p += p0(y) - p0.mean(g.h)
        f[0] -= u0(y, 2)
        f[1] += p0(y, 1)
        f[2] -= w0(y, 2)
    return u, p, f


def _check_manufactured(g, modes, mean=None, tol=1e-8):
    ue, pe, f = _manufactured(g, modes, mean)
    bot, top = _walls(ue)
    u, p = g.solve(f, bot, top, return_pressure=True)
    assert _rel(u, ue) <= tol
    assert _rel(p, pe) <= tol
    assert np.abs(_divergence(g, u)).max() <= tol * np.abs(ue).max()
    return bot, top


@pytest.mark.parametrize("nx, nz", [(12, 10), (11, 9)])
def test_manufactured_single_oblique_mode_moving_walls(nx, nz):
    lx, lz, h = 3.0, 4.0, 2.0
    g = SlitStokes(lx, lz, h, nx, nz, 32)
    modes = [(2 * np.pi / lx, -4 * np.pi / lz,
              _Exp(0.3 + 0.2j, 0.7 + 1.3j), _Exp(0.5, -0.4 + 0.9j), _Exp(0.8 - 0.1j, 0.2 + 0.5j))]
    bot, top = _check_manufactured(g, modes)
    # the wall data are non-zero and vary in x and z
    for w in (bot, top):
        assert all(np.ptp(w[c], axis=0).max() > 0.1 and np.ptp(w[c], axis=1).max() > 0.1
                   for c in range(3))


def test_manufactured_several_modes_and_mean_flow():
    lx, lz, h = 3.0, 4.0, 2.0
    g = SlitStokes(lx, lz, h, 12, 10, 32)
    e = _Exp
    modes = [(2 * np.pi / lx, 0.0, e(0.3 + 0.2j, 0.7 + 1.3j), e(0.5, -0.4 + 0.9j),
              e(0.8 - 0.1j, 0.2 + 0.5j)),
             (4 * np.pi / lx, -2 * np.pi / lz, e(-0.4 + 0.1j, -0.6 + 1.1j), e(0.2j, 0.5 + 0.3j),
              e(0.3, 0.9j)),
             (-2 * np.pi / lx, 6 * np.pi / lz, e(0.25, 1.2 - 0.8j), e(-0.3, 0.1 + 1.7j),
              e(0.4j, -0.3 + 0.2j)),
             (0.0, 8 * np.pi / lz, e(0.1 - 0.2j, 0.4 + 2.0j), e(0.3, -1.0j), e(0.2, 0.6))]
    mean = (_Exp(0.5 + 0.5j, 0.3 + 1j), _Exp(-0.2, 0.8j), _Exp(0.3, 0.4 - 0.6j), 0.37)
    _check_manufactured(g, modes, mean)


def test_refined_output_is_the_exact_flow_on_the_finer_grid():
    """solve(refine=...) returns the same band-limited flow on a finer x–z grid: the
    manufactured solution there, to the solver's accuracy (no second transform)."""
    lx, lz, h = 3.0, 4.0, 2.0
    g = SlitStokes(lx, lz, h, 12, 10, 32)
    fine = SlitStokes(lx, lz, h, 22, 20, 32)
    modes = [(2 * np.pi / lx, -4 * np.pi / lz,
              _Exp(0.3 + 0.2j, 0.7 + 1.3j), _Exp(0.5, -0.4 + 0.9j), _Exp(0.8 - 0.1j, 0.2 + 0.5j)),
             (4 * np.pi / lx, 2 * np.pi / lz, _Exp(-0.4 + 0.1j, -0.6 + 1.1j), _Exp(0.2j, 0.5 + 0.3j),
              _Exp(0.3, 0.9j))]
    mean = (_Exp(0.5 + 0.5j, 0.3 + 1j), _Exp(-0.2, 0.8j), _Exp(0.3, 0.4 - 0.6j), 0.37)
    ue, _, f = _manufactured(g, modes, mean)
    ue_fine = _manufactured(fine, modes, mean)[0]
    u = g.solve(f, *_walls(ue), refine=(22, 20))
    assert u.shape == ue_fine.shape
    assert _rel(u, ue_fine) <= 1e-8
    assert np.array_equal(g.solve(f, *_walls(ue), refine=(12, 10)), g.solve(f, *_walls(ue)))
    with pytest.raises(ValueError, match="coarser"):
        g.solve(f, *_walls(ue), refine=(10, 10))


def test_manufactured_fails_for_a_wrong_force():
    # the manufactured checks can fail: a 1 % error in one force mode is seen
    lx, lz, h = 3.0, 4.0, 2.0
    g = SlitStokes(lx, lz, h, 12, 10, 32)
    modes = [(2 * np.pi / lx, 2 * np.pi / lz,
              _Exp(0.3, 0.7 + 1.3j), _Exp(0.5, 0.9j), _Exp(0.8, 0.5j))]
    ue, _, f = _manufactured(g, modes)
    u = g.solve(1.01 * f, *_walls(ue))
    assert _rel(u, ue) > 1e-4


# --------------------------------------------------------- spectral convergence
LX, H, LZ, ALPHA = 9.0, 10.0, 9.0, 2.0
X0 = np.array([4.1, 3.3, 5.2])
F0 = np.array([1.0, 0.5, -0.7])


def _blob(g, force=F0, x0=X0):
    x, y, z = np.meshgrid(g.x, g.y, g.z, indexing="ij")
    e = np.exp(-ALPHA ** 2 * ((x - x0[0]) ** 2 + (y - x0[1]) ** 2 + (z - x0[2]) ** 2))
    return np.asarray(force, float)[:, None, None, None] * e


def test_spectral_convergence_in_y():
    fine = SlitStokes(LX, LZ, H, 24, 24, 96)
    u_fine = fine.solve(_blob(fine))
    diff = []
    for ny in (48, 64):
        g = SlitStokes(LX, LZ, H, 24, 24, ny)
        u = np.einsum("ij,cxjz->cxiz", lobatto_interpolation(g.y, fine.y), g.solve(_blob(g)))
        diff.append(_rel(u, u_fine))
    assert diff[0] > 1e-6                       # not yet resolved at ny = 48 ...
    assert diff[1] < 1e-2 * diff[0]             # ... then orders of magnitude per step
    assert diff[1] < 1e-5


def test_spectral_convergence_in_x():
    fine = SlitStokes(LX, LZ, H, 96, 96, 48)
    u_fine = fine.solve(_blob(fine))
    diff = []
    for n in (16, 32, 48):
        g = SlitStokes(LX, LZ, H, n, n, 48)
        s = 96 // n                             # its points are every s-th fine point
        diff.append(_rel(g.solve(_blob(g)), u_fine[:, ::s, :, ::s]))
    assert diff[0] > 1e-3
    assert diff[1] < 1e-2 * diff[0] and diff[2] < 1e-2 * diff[1] and diff[2] < 1e-8


# ------------------------------------------------------------------- physics
def test_plane_mean_is_the_couette_green_function_integral():
    g = SlitStokes(LX, LZ, H, 32, 32, 96)
    u = g.solve(_blob(g))
    mean = u[0].mean(axis=(0, 2))              # the k = 0 mode

    def fbar(t):                                # plane mean of the blob's f_x
        return F0[0] * np.pi / (ALPHA ** 2 * LX * LZ) * np.exp(-ALPHA ** 2 * (t - X0[1]) ** 2)

    def g1(y, t):
        return min(y, t) * (H - max(y, t)) / H

    exact = np.array([quad(lambda t: g1(y, t) * fbar(t), 0.0, H, points=[y, X0[1]],
                           epsabs=0.0, epsrel=1e-13, limit=200)[0] for y in g.y])
    assert _rel(mean, exact) <= 1e-8
    assert _rel(u[2].mean(axis=(0, 2)), exact * F0[2] / F0[0]) <= 1e-8
    assert np.abs(u[1].mean(axis=(0, 2))).max() <= 1e-14 * np.abs(u).max()


def test_wall_normal_force_gives_no_mean_flow():
    g = SlitStokes(LX, LZ, H, 24, 24, 48)
    u = g.solve(_blob(g, force=(0.0, 1.0, 0.0)))
    assert np.abs(u).max() > 1e-3
    assert np.abs(u.mean(axis=(1, 3))).max() <= 1e-14 * np.abs(u).max()


def test_walls_at_rest_and_reflection():
    g = SlitStokes(LX, LZ, H, 24, 20, 48)
    f = _blob(g)
    u = g.solve(f)
    assert np.abs(u[:, :, [0, -1], :]).max() <= 1e-12 * np.abs(u).max()
    flip = np.array([1.0, -1.0, 1.0])[:, None, None, None]
    u_mirror = g.solve(flip * f[:, :, ::-1, :])
    assert _rel(u_mirror, flip * u[:, :, ::-1, :]) <= 1e-12
    # with moving walls too: the walls swap and v changes sign
    phase = np.random.default_rng(1).uniform(0.0, 6.0, (2, 3, 2))
    x, z = np.meshgrid(g.x, g.z, indexing="ij")
    bot = np.stack([np.cos(2 * np.pi * x / LX + c) * np.sin(2 * np.pi * z / LZ + d)
                    for c, d in phase[0]])
    top = np.stack([np.sin(4 * np.pi * x / LX + c) + np.cos(2 * np.pi * z / LZ + d)
                    for c, d in phase[1]])
    bot[1] -= bot[1].mean()
    top[1] -= top[1].mean()
    u = g.solve(f, bot, top)
    u_mirror = g.solve(flip * f[:, :, ::-1, :], flip[:, 0] * top, flip[:, 0] * bot)
    assert _rel(u_mirror, flip * u[:, :, ::-1, :]) <= 1e-12


def test_superposition():
    g = SlitStokes(LX, LZ, H, 20, 24, 40)
    rng = np.random.default_rng(3)
    f1, f2 = _blob(g), _blob(g, force=(0.2, -1.0, 0.4), x0=(7.0, 6.5, 1.0))
    w = [rng.normal(size=g.wall_shape) for _ in range(4)]
    for a in w:
        a[1] -= a[1].mean()
    u1 = g.solve(f1, w[0], w[1])
    u2 = g.solve(f2, w[2], w[3])
    u = g.solve(f1 - 2.5 * f2, w[0] - 2.5 * w[2], w[1] - 2.5 * w[3])
    assert _rel(u, u1 - 2.5 * u2) <= 1e-12


def test_uniform_through_flow_and_mass_conservation():
    g = SlitStokes(LX, LZ, H, 8, 8, 16)
    wall = np.zeros(g.wall_shape)
    wall[1] = 0.3
    u = g.solve(np.zeros(g.shape), wall, wall)
    assert np.abs(u[1] - 0.3).max() <= 1e-14 and np.abs(u[[0, 2]]).max() <= 1e-14
    with pytest.raises(ValueError, match="mass conservation"):
        g.solve(np.zeros(g.shape), wall, None)


def test_nyquist_modes_are_dropped():
    g = SlitStokes(LX, LZ, H, 8, 10, 16)
    x = g.x[None, :, None, None]
    f = np.zeros(g.shape)
    f[:] = np.cos(np.pi * g.nx * x / LX)        # the x Nyquist mode (−1)^i
    wall = np.zeros(g.wall_shape)
    wall[0] = np.cos(np.pi * g.nz * g.z / LZ)[None, :]
    u = g.solve(f, wall, wall)
    assert np.abs(u).max() <= 1e-14
    f[0] += 1.0                                 # the rest is kept
    assert np.abs(g.solve(f)[0].mean(axis=(0, 2)) - g.y * (H - g.y) / 2).max() <= 1e-10


# ---------------------------------------------------------------- bad input
def test_bad_input():
    g = SlitStokes(LX, LZ, H, 8, 8, 16)
    f = np.zeros(g.shape)
    with pytest.raises(ValueError, match="f must have shape"):
        g.solve(f[:, :, :-1])
    bad = f.copy()
    bad[1, 2, 3, 4] = np.nan
    with pytest.raises(ValueError, match="f contains non-finite"):
        g.solve(bad)
    with pytest.raises(ValueError, match="f must be real"):
        g.solve(f + 0j)
    with pytest.raises(ValueError, match="u_bot must have shape"):
        g.solve(f, np.zeros((3, 8, 9)))
    wall = np.zeros(g.wall_shape)
    wall[0, 0, 0] = np.inf
    with pytest.raises(ValueError, match="u_top contains non-finite"):
        g.solve(f, None, wall)
    for args, what in [((LX, LZ, H, 8, 8, 7), "ny"), ((LX, LZ, H, 3, 8, 16), "nx"),
                       ((LX, LZ, H, 8, 2.5, 16), "nz"), ((-1.0, LZ, H, 8, 8, 16), "lx"),
                       ((LX, LZ, 0.0, 8, 8, 16), "h"), ((LX, np.nan, H, 8, 8, 16), "lz")]:
        with pytest.raises(ValueError, match=what):
            SlitStokes(*args)
    with pytest.raises(ValueError, match="workers"):
        SlitStokes(LX, LZ, H, 8, 8, 16, workers=0)


def test_solve_runs_its_matrix_products_on_one_blas_thread(monkeypatch):
    """A multithreaded OpenBLAS keeps spinning after each product and took the second core
    from the numba kernels that follow (a scene evaluation 258 → 205 ms when limited)."""
    from threadpoolctl import threadpool_info

    g = SlitStokes(3.0, 4.0, 2.0, 8, 10, 16)
    seen = []
    spectral = g._spectral

    def spy(*args, **kwargs):
        seen.extend(p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas")
        return spectral(*args, **kwargs)

    monkeypatch.setattr(g, "_spectral", spy)
    g.solve(np.random.default_rng(0).normal(size=g.shape))
    if not seen:
        pytest.skip("no BLAS library reported by threadpoolctl")
    assert set(seen) == {1}
