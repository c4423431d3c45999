"""The periodic-slit Green's function (GGEM) against exact references."""
import numpy as np
import pytest

from bie.slit import _kernels as KS
from bie import greens
from bie.errors import GeometryError
from bie.slit import PeriodicSlit, SlitSettings

LX, H, LZ = 6.0, 5.0, 6.0


@pytest.fixture(scope="module")
def slit():
    return PeriodicSlit(LX, H, LZ, tol=1e-6)


def _plane(y, n=24, lx=LX, lz=LZ):
    gx, gz = np.meshgrid(np.arange(n) * lx / n, np.arange(n) * lz / n, indexing="ij")
    return np.stack([gx.ravel(), np.full(gx.size, y), gz.ravel()], axis=1)


# ------------------------------------------------------------ kernels vs NumPy
def _screened_np(r, f, alpha):
    from scipy.special import erfc

    rn = np.linalg.norm(r, axis=-1, keepdims=True)
    e = 2 * alpha / np.sqrt(np.pi) * np.exp(-(alpha * rn) ** 2)
    rr = np.sum(r * f, axis=-1, keepdims=True) * r / rn**2
    return (erfc(alpha * rn) / rn - e) * f + (erfc(alpha * rn) / rn + e) * rr


def test_screened_plus_smooth_is_the_stokeslet():
    """S_l + S_g = S (numba kernels), S_l against its NumPy form, S_g(0) = 4α/√π."""
    rng = np.random.default_rng(0)
    alpha = 1.7
    r = rng.normal(size=(200, 3)) * rng.uniform(0.01, 2.0, (200, 1))
    f = rng.normal(size=(200, 3))
    sl = np.array([KS.screened_dot(*a, *b, alpha) for a, b in zip(r, f)])
    sg = np.array([KS.smooth_dot(*a, *b, alpha) for a, b in zip(r, f)])
    s = greens.stokeslet_dot_np(r, f)
    assert np.abs(sl + sg - s).max() <= 1e-11 * np.abs(s).max()
    assert np.abs(sl - _screened_np(r, f, alpha)).max() <= 1e-12 * np.abs(s).max()
    assert np.allclose(KS.smooth_dot(0.0, 0.0, 0.0, 1.0, 2.0, 3.0, alpha),
                       4 * alpha / np.sqrt(np.pi) * np.array([1.0, 2.0, 3.0]), rtol=1e-14)


def _screened_sum_brute(targets, tsource, sources, forces, slit):
    """The local sum by brute force over all pairs (minimum image in x and z): the
    reference of the cell-list kernel, built from the pointwise kernels tested above."""
    s = slit.settings
    out = np.zeros_like(targets)
    for t, (x0, me) in enumerate(zip(targets, tsource)):
        for j, (xs, fs) in enumerate(zip(sources, forces)):
            r = x0 - xs
            r[0] -= slit.lx * np.round(r[0] / slit.lx)
            r[2] -= slit.lz * np.round(r[2] / slit.lz)
            rxz = r[0] ** 2 + r[2] ** 2
            if s.images:
                sy = xs[1]
                if rxz + (x0[1] + sy) ** 2 < s.image_cutoff ** 2:
                    out[t] += KS.screened_image_dot(r[0], x0[1] + sy, r[2], sy, *fs, s.alpha)
                ryt = 2 * slit.h - x0[1] - sy
                if rxz + ryt ** 2 < s.image_cutoff ** 2:
                    u = KS.screened_image_dot(r[0], ryt, r[2], slit.h - sy, fs[0], -fs[1],
                                              fs[2], s.alpha)
                    out[t] += [u[0], -u[1], u[2]]
            if j == me:
                out[t] -= 4 * s.alpha / np.sqrt(np.pi) * fs
            elif rxz + r[1] ** 2 < s.cutoff ** 2:
                out[t] += KS.screened_dot(*r, *fs, s.alpha)
    return out


@pytest.mark.parametrize("box", [(3.5, 5.0, 3.5), (13.0, 7.0, 11.0)])
def test_local_sum_matches_brute_force(box):
    """The cell-list local sum (sources copied in cell order, minimum images, wall
    images near the walls, own-source limit) equals the all-pairs sum to 1e-12, for
    unwrapped coordinates several periods away and for nodes at the period's end, in a
    box where the stencil of a target near a wall covers a whole period (3.5 × 5 × 3.5:
    6 cells, stencil 7) and in one where no stencil does."""
    lx, h, lz = box
    g = PeriodicSlit(lx, h, lz, tol=1e-4)
    ncx, wi = g._cells[0], g._stencil[1]
    assert (2 * wi + 1 > ncx) == (lx < 5)
    rng = np.random.default_rng(4)
    n = 150
    src = rng.uniform(size=(n, 3)) * [lx, h - 0.2, lz] + [0.0, 0.1, 0.0]
    src[:, 0] += rng.integers(-3, 4, n) * lx
    src[:, 2] += rng.integers(-3, 4, n) * lz
    # nodes at the period's end, one of them just below 0, whose x/lx rounds up to a whole
    # period: the cell list files it at 0 and its coordinate must agree
    src[:3, 0] = [-1e-17, 0.05, lx - 0.05]
    src[:3, 2] = 0.5 * lz
    f = rng.normal(size=(n, 3))
    tgt = np.concatenate([src[:60], rng.uniform(size=(40, 3)) * [3 * lx, h, lz]])
    tgt[60:70, 1] = rng.uniform(0.0, 0.3, 10)            # targets near both walls
    tgt[70:80, 1] = h - rng.uniform(0.0, 0.3, 10)
    me = np.concatenate([np.arange(60), np.full(40, -1)])
    got = g.local(tgt, src, f, me)
    ref = _screened_sum_brute(tgt, me, src, f, g)
    assert np.abs(got - ref).max() <= 1e-12 * np.abs(ref).max()
    # skipping by owner is for the sources as their own targets
    with pytest.raises(ValueError, match="targets to be the sources"):
        g.local(tgt, src, f, me, skip=(np.zeros(n, dtype=np.int64), np.ones((1, 1), dtype=bool)))
    # the check can fail: dropping the wall images is seen
    assert np.abs(got[60:80] - _screened_sum_brute(
        tgt[60:80], me[60:80], src, f, _without_images(g))).max() > 1e-6 * np.abs(ref).max()


def _without_images(g):
    import dataclasses
    return PeriodicSlit(g.lx, g.h, g.lz, settings=dataclasses.replace(g.settings, images=False))


def _grid_offsets(g, src):
    """Offsets of every grid point of the slit g from src, minimum image in x and z."""
    s = g.settings
    x, z = np.arange(s.nx) * g.lx / s.nx, np.arange(s.nz) * g.lz / s.nz
    d = np.stack(np.meshgrid(x - src[0], g.ygrid - src[1], z - src[2], indexing="ij"), axis=-1)
    d[..., 0] -= g.lx * np.round(d[..., 0] / g.lx)
    d[..., 2] -= g.lz * np.round(d[..., 2] / g.lz)
    return d


def _gauss_np(u, alpha):
    """The modified Gaussian g(r) = N e^{−α²r²}(5/2 − α²r²) at u = α²r², its gradient factor
    (∇g = G(u) r) and its Laplacian, N = α³π^{−3/2} (module docstrings of bie.slit.green)."""
    n = alpha**3 / np.pi**1.5
    e = n * np.exp(-u)
    return e * (2.5 - u), -2 * alpha**2 * e * (3.5 - u), alpha**2 * e * (-21 + 24 * u - 4 * u**2)


def test_modified_gaussian_derivatives_match_finite_differences():
    """∇g and ∇²g of the reference below, against central differences of g."""
    alpha, h = 1.7, 1e-4
    x = np.array([0.31, -0.52, 0.44])
    g = lambda p: _gauss_np(alpha**2 * (p @ p), alpha)[0]  # noqa: E731
    grad = np.array([(g(x + h * e) - g(x - h * e)) / (2 * h) for e in np.eye(3)])
    lap = sum((g(x + h * e) - 2 * g(x) + g(x - h * e)) / h**2 for e in np.eye(3))
    _, gf, lp = _gauss_np(alpha**2 * (x @ x), alpha)
    assert np.allclose(grad, gf * x, rtol=1e-7) and lap == pytest.approx(lp, rel=1e-5)


def _spread_np(g, sources, forces):
    """Σ_s F_s g(x − x_s) at the grid points within the support ball (bie.slit.green)."""
    s = g.settings
    out = np.zeros(g.stokes.shape)
    for src, f in zip(sources, forces):
        d = _grid_offsets(g, src)
        r2 = np.sum(d * d, axis=-1)
        w = np.where(r2 <= s.support**2, _gauss_np(s.alpha**2 * r2, s.alpha)[0], 0.0)
        out += f[:, None, None, None] * w
    return out


def _spread_images_np(g, sources, forces):
    """The smoothed Blake images (bie.slit._kernels.spread_images) of the sources within the
    image cutoff of a wall, in each wall's primed frame (y' = σ(y − wall), σ = ±1):
    d' = −F' g(r) + hh² g' ∇²g(r) − 2 hh e_y (g'·∇g(r)), r = x' − (x_s, −hh, z_s), g' = M F',
    on the cube |r_x|, |r_z| ≤ support, 0 < r_y ≤ support."""
    s = g.settings
    sup, out = s.image_support, np.zeros(g.stokes.shape)
    for src, f in zip(sources, forces):
        for sigma, wall in ((1.0, 0.0), (-1.0, g.h)):
            hh = sigma * (src[1] - wall)
            if hh >= s.image_cutoff:
                continue
            d = _grid_offsets(g, src)
            d[..., 1] = sigma * (g.ygrid[None, :, None] - wall) + hh
            fp = np.array([f[0], sigma * f[1], f[2]])
            gp = fp * [1, -1, 1]
            u = s.alpha**2 * np.sum(d * d, axis=-1)
            g0, gf, lap = _gauss_np(u, s.alpha)
            dp = (-fp * g0[..., None] + hh**2 * gp * lap[..., None]
                  - 2 * hh * np.array([0, 1, 0]) * (gf * (d @ gp))[..., None])
            inside = (np.abs(d[..., 0]) <= sup) & (np.abs(d[..., 2]) <= sup) & (d[..., 1] <= sup)
            dp = np.where(inside[..., None], dp, 0.0)
            dp[..., 1] *= sigma                              # back to the slit's y
            out += np.moveaxis(dp, -1, 0)
    return out


def test_spreading_kernels_match_numpy():
    """spread and spread_images (one chunk and two) against the NumPy references, sources
    anywhere in the slit, near both walls among them."""
    g = PeriodicSlit(LX, H, LZ, tol=1e-4)
    s = g.settings
    rng = np.random.default_rng(11)
    src = rng.uniform([0, 0.05, 0], [LX, H - 0.05, LZ], (40, 3))
    src[:4, 1] = [0.1, 0.7, H - 0.3, H - 1.2]
    f = rng.normal(size=src.shape)
    ref = _spread_np(g, src, f)
    got = np.zeros(g.stokes.shape)
    KS.spread(src, f, s.alpha, LX, LZ, s.nx, s.nz, g.ygrid, s.support, got)
    assert np.abs(got - ref).max() <= 1e-13 * np.abs(ref).max()
    ref_i = _spread_images_np(g, src, f)
    got_i = np.zeros(g.stokes.shape)
    KS.spread_images(src, f, s.alpha, LX, LZ, s.nx, s.nz, g.ygrid, s.image_support, H,
                     s.image_cutoff, got_i)
    assert np.abs(ref_i).max() > 0.05 * np.abs(ref).max()   # the images do reach the slit
    assert np.abs(got_i - ref_i).max() <= 1e-13 * np.abs(ref_i).max()
    for chunks in (1, 2):
        grids = np.zeros((chunks,) + g.stokes.shape)
        KS.spread_chunks(src, f, s.alpha, LX, LZ, s.nx, s.nz, g.ygrid, s.support, H, s.image_cutoff,
                         s.image_support, True, grids)
        assert np.abs(grids.sum(axis=0) - ref - ref_i).max() <= 1e-13 * np.abs(ref).max()


def test_gather_kernel_matches_scipy_interpolants():
    """gather: p-point Lagrange in x and z on the stencil around the target (periodic) and
    Chebyshev–Lobatto interpolation in y, against scipy's BarycentricInterpolator and an exact
    polynomial fit, on a random field (a target on a y node takes that node's value)."""
    from scipy.interpolate import BarycentricInterpolator

    from bie.slit.chebyshev import lobatto_points, lobatto_weights

    nx, nz, ny, p, lx, lz, hh = 12, 10, 9, 6, 5.0, 4.0, 3.0
    yg = lobatto_points(ny - 1, hh)
    rng = np.random.default_rng(12)
    u = rng.normal(size=(3, nx, nz, ny))
    tg = rng.uniform([0, 0, 0], [lx, hh, lz], (30, 3))
    tg[0, 1] = yg[3]
    got = np.empty_like(tg)
    KS.gather(u, tg, lx, lz, yg, lobatto_weights(ny - 1), p, got)
    for t, (x, y, z) in enumerate(tg):
        fx, fz = x * nx / lx, z * nz / lz
        i0, k0 = int(np.floor(fx)) - (p // 2 - 1), int(np.floor(fz)) - (p // 2 - 1)
        ii, kk = np.arange(i0, i0 + p), np.arange(k0, k0 + p)
        line = u[:, ii[:, None] % nx, kk[None, :] % nz, :]            # (3, p, p, ny)
        at_y = BarycentricInterpolator(yg, np.moveaxis(line, -1, 0).reshape(ny, -1))(y)
        at_y = np.asarray(at_y).reshape(3, p, p)
        lag = lambda nodes, t0: np.array([np.polynomial.polynomial.polyval(  # noqa: E731
            t0, np.polynomial.polynomial.polyfit(nodes, np.eye(p)[a], p - 1)) for a in range(p)])
        ref = np.einsum("a,b,dab->d", lag(ii, fx), lag(kk, fz), at_y)
        assert np.abs(got[t] - ref).max() <= 1e-10 * np.abs(u).max(), t


def test_screened_table_matches_the_kernel():
    """The local sum's Hermite table of S_l agrees with the closed form to 1e-13 of the
    Stokeslet (the velocity scale) over (0, r_c), and to 1e-9 of S_l itself; a table of
    64 intervals is far off (the check can fail)."""
    from bie.slit.green import screened_table

    alpha, rc = 1.77, 2.0
    rng = np.random.default_rng(3)
    r = rng.normal(size=(500, 3))
    r *= (rng.uniform(0.01, rc * (1 - 1e-12), 500) / np.linalg.norm(r, axis=1))[:, None]
    f = rng.normal(size=(500, 3))
    exact = np.array([KS.screened_dot(*a, *b, alpha) for a, b in zip(r, f)])
    scale = np.abs(greens.stokeslet_dot_np(r, f)).max(axis=1)
    for intervals, bound in ((4096, 1e-13), (64, None)):
        tab, ih = screened_table(alpha, rc, intervals)
        got = np.array([KS.screened_dot_table(*a, *b, tab, ih) for a, b in zip(r, f)])
        err = np.abs(got - exact).max(axis=1)
        if bound:
            assert np.all(err <= bound * scale)
            assert np.all(err <= 1e-9 * np.abs(exact).max(axis=1))
        else:
            assert np.any(err > 1e-9 * scale)


def test_smooth_kernel_series_branch_is_continuous():
    """S_g on both sides of the small-r series switch (αr = 0.2) agrees to 1e-12."""
    alpha = 2.0
    for x in (0.2 - 1e-9, 0.2 + 1e-9):
        a = np.array(KS.smooth_dot(x / alpha, 0.0, 0.0, 1.0, 1.0, 0.0, alpha))
        b = np.array(KS.smooth_dot((0.4 - x) / alpha, 0.0, 0.0, 1.0, 1.0, 0.0, alpha))
        assert np.abs(a - b).max() <= 1e-8   # smooth in r: the two sides nearly equal
    r = 0.2 / alpha
    lo = np.array(KS.smooth_dot(r * (1 - 1e-12), 0, 0, 1.0, 0.0, 0.0, alpha))
    hi = np.array(KS.smooth_dot(r * (1 + 1e-12), 0, 0, 1.0, 0.0, 0.0, alpha))
    assert np.abs(lo - hi).max() <= 1e-12 * np.abs(lo).max()


# ------------------------------------------------------------- exact references
@pytest.mark.parametrize("y0", [1.7, 0.4])
def test_plane_average_is_couette_like(slit, y0):
    """⟨u⟩(y) = 8πF/(Lx Lz) · min(y, y0)(H − max(y, y0))/H for a force parallel to the walls.

    Planes at least 0.75 from the source, where the 24×24 plane sample integrates
    the (smooth there) field spectrally; also the wall-normal mean vanishes.
    """
    src = np.array([[1.0, y0, 2.0]])
    for y in np.linspace(0.25, H - 0.25, 10):
        if abs(y - y0) < 0.75:
            continue
        u = slit.point_forces(_plane(y), src, np.array([[1.0, 0.0, 0.0]]))
        exact = 8 * np.pi / (LX * LZ) * min(y, y0) * (H - max(y, y0)) / H
        assert abs(u[:, 0].mean() / exact - 1) <= 1e-6
        assert abs(u[:, 1].mean()) <= 1e-6 * exact


def test_wall_normal_force_has_zero_plane_average(slit):
    src = np.array([[0.3, 2.2, 4.0]])
    for y in (0.5, 1.2, 3.5, 4.6):
        u = slit.point_forces(_plane(y), src, np.array([[0.0, 1.0, 0.0]]))
        scale = np.abs(u).max()
        assert np.abs(u.mean(axis=0)).max() <= 1e-6 * scale


@pytest.mark.parametrize("gap,bound", [(2.4, 1e-12), (1.0, 1e-8), (0.3, 1e-8), (0.1, 1e-8),
                                       (0.05, 1e-8)])
def test_no_slip_on_both_walls(slit, gap, bound):
    """u = 0 on both walls for sources at ``gap`` from them, relative to the largest
    velocity in the sources' own layer (the target 1e-8).  Sources nearer a wall than
    the image cutoff (2.0 here) carry the screened wall images (measured, tol 1e-6:
    7.8e-9 at gap 0.3, 3.4e-9 at 0.1, 4.8e-9 at 0.05, 3.2e-9 at 1, 1e-14 beyond the
    cutoff)."""
    rng = np.random.default_rng(4)
    src = rng.uniform([0, gap, 0], [LX, H - gap, LZ], (20, 3))
    src[:10, 1] = gap
    src[10:, 1] = H - gap
    f = rng.normal(size=(20, 3))
    layer = rng.uniform([0, 0, 0], [LX, 0, LZ], (400, 3))
    layer[:, 1] = gap
    scale = np.abs(slit.point_forces(layer, src, f)).max()
    for y in (1e-13, H - 1e-13):
        pts = rng.uniform([0, y, 0], [LX, y, LZ], (200, 3))
        pts[:, 1] = y
        assert np.abs(slit.point_forces(pts, src, f)).max() <= bound * scale


def test_without_wall_images_near_wall_sources_slip():
    """The screened wall images are what makes near-wall sources exact: without
    them (``images=False``) sources 0.3 from the wall leave ≥ 10× the slip on the
    wall grid's gaps (the wall data then vary on the scale of the source's
    distance, finer than the grid; measured 8.4e-5 against 2.9e-9 of the scale)."""
    import dataclasses

    s = dataclasses.replace(SlitSettings.for_tolerance(LX, H, LZ, 1e-6), images=False)
    g = PeriodicSlit(LX, H, LZ, settings=s)
    with_images = PeriodicSlit(LX, H, LZ, tol=1e-6)
    rng = np.random.default_rng(4)
    src = rng.uniform([0, 0.3, 0], [LX, 0.3, LZ], (10, 3))
    src[:, 1] = 0.3
    f = rng.normal(size=(10, 3))
    layer = rng.uniform([0, 0.3, 0], [LX, 0.3, LZ], (400, 3))
    layer[:, 1] = 0.3
    pts = rng.uniform([0, 0, 0], [LX, 0, LZ], (200, 3))
    pts[:, 1] = 1e-13
    scale = np.abs(g.point_forces(layer, src, f)).max()
    slip = np.abs(g.point_forces(pts, src, f)).max()
    assert slip >= 10 * np.abs(with_images.point_forces(pts, src, f)).max()
    assert slip >= 1e-6 * scale


def test_screened_image_kernel_matches_finite_differences():
    """I_l = −S_l(R)F + h²∇²S_l(R)g − 2h g_k ∂_k S_l,iy(R), g = MF: the numba kernel
    against central differences of the screened kernel (1e-6 relative)."""
    alpha, hh, d = 1.3, 0.4, 1e-4

    def kmat(r):
        return np.array([KS.screened_dot(*r, *e, alpha) for e in np.eye(3)]).T

    rng = np.random.default_rng(0)
    for _ in range(4):
        r = rng.normal(size=3) * 0.8
        r[1] = abs(r[1]) + 0.3
        f = rng.normal(size=3)
        g = f * [1, -1, 1]
        lap = sum((kmat(r + e * d) - 2 * kmat(r) + kmat(r - e * d)) / d**2 for e in np.eye(3))
        dk = np.stack([(kmat(r + e * d) - kmat(r - e * d)) / (2 * d) for e in np.eye(3)], -1)
        ref = -kmat(r) @ f + hh**2 * lap @ g - 2 * hh * dk[:, 1, :] @ g
        got = np.array(KS.screened_image_dot(*r, hh, *f, alpha))
        assert np.abs(got - ref).max() <= 1e-6 * np.abs(ref).max()


def test_reciprocity_and_midplane_symmetry():
    """G_ij(x, x') = G_ji(x', x); reflection y → H − y maps G to M G M, M = diag(1, −1, 1)
    (to 1e-7 with the settings for tol 1e-7)."""
    slit = PeriodicSlit(LX, H, LZ, tol=1e-7)
    a = np.array([0.5, 1.1, 4.2])
    b = np.array([2.9, 3.7, 0.8])
    gab, gba = slit.tensor(a, b), slit.tensor(b, a)
    assert np.abs(gab - gba.T).max() <= 1e-7 * np.abs(gab).max()
    m = np.diag([1.0, -1.0, 1.0])
    ra, rb = a * [1, -1, 1] + [0, H, 0], b * [1, -1, 1] + [0, H, 0]
    assert np.abs(slit.tensor(ra, rb) - m @ gab @ m).max() <= 1e-7 * np.abs(gab).max()


def test_independent_of_the_splitting():
    """The total velocity does not depend on α (grid scaled with it): ≤ 1e-6 relative
    when α is halved or doubled (box 8 × 5 × 8, settings for tol 1e-6; measured
    9.9e-8 and 7.8e-8)."""
    lx = lz = 8.0
    rng = np.random.default_rng(5)
    src = rng.uniform([0, 0.6, 0], [lx, H - 0.6, lz], (6, 3))
    f = rng.normal(size=(6, 3))
    tg = rng.uniform([0, 0.2, 0], [lx, H - 0.2, lz], (40, 3))
    res = []
    for alpha in (1.6, 3.2, 6.4):
        s = SlitSettings.for_tolerance(lx, H, lz, 1e-6, alpha=alpha)
        res.append(PeriodicSlit(lx, H, lz, settings=s).point_forces(tg, src, f))
    scale = np.abs(res[1]).max()
    assert np.abs(res[0] - res[1]).max() <= 1e-6 * scale
    assert np.abs(res[2] - res[1]).max() <= 1e-6 * scale


def test_supercell_invariance():
    """A 2×1×2 copy of the box (forces copied) gives the same velocities."""
    rng = np.random.default_rng(6)
    lx, lz = 4.0, 4.0
    src = rng.uniform([0, 0.6, 0], [lx, H - 0.6, lz], (5, 3))
    f = rng.normal(size=(5, 3))
    tg = rng.uniform([0, 0.3, 0], [lx, H - 0.3, lz], (30, 3))
    one = PeriodicSlit(lx, H, lz, tol=1e-7).point_forces(tg, src, f)
    shifts = [np.array([i * lx, 0, k * lz]) for i in (0, 1) for k in (0, 1)]
    big = PeriodicSlit(2 * lx, H, 2 * lz, tol=1e-7)
    four = big.point_forces(tg, np.concatenate([src + s for s in shifts]), np.tile(f, (4, 1)))
    assert np.abs(four - one).max() <= 1e-6 * np.abs(one).max()


def test_fft_threads_do_not_change_the_velocity():
    """The FFTs on two threads (the scenes pass numba's thread count) give the one-thread
    velocities to rounding."""
    rng = np.random.default_rng(8)
    src = rng.uniform([0, 0.6, 0], [LX, H - 0.6, LZ], (7, 3))
    f = rng.normal(size=(7, 3))
    tg = rng.uniform([0, 0.3, 0], [LX, H - 0.3, LZ], (25, 3))
    one = PeriodicSlit(LX, H, LZ, tol=1e-6).point_forces(tg, src, f)
    two = PeriodicSlit(LX, H, LZ, tol=1e-6, workers=2).point_forces(tg, src, f)
    assert np.abs(two - one).max() <= 1e-13 * np.abs(one).max()


def _wide(hh, lx, alpha=1.0):
    return PeriodicSlit(lx, hh, lx, settings=SlitSettings.for_tolerance(lx, hh, lx, 1e-5,
                                                                          alpha=alpha))


def test_wide_slit_approaches_blake_near_a_wall():
    """H = 40, sources at h = 1.5 and 3 above y = 0: the Blake tensor to ≤ 1e-3.

    The box (24 × 40 × 24) is periodic, so the reference is Blake summed over
    the 5 × 5 nearest periodic images: for a wall-normal force and for a
    force-free pair of parallel forces, whose wall-bounded far fields decay like
    r⁻³ and converge (measured 2.6e-7 to 2.4e-5 off; 1e-3 for the single
    wall-normal force without images at h = 3).  A single parallel force drives the box's
    Couette-like mean flow, which is not part of Blake's solution.
    """
    lx = 24.0
    g = _wide(40.0, lx)
    blake = greens.blake(0.0)
    rng = np.random.default_rng(8)
    for h in (1.5, 3.0):
        tg = np.array([12.0, h, 12.0]) + rng.uniform(-1.5, 1.5, (20, 3))
        tg[:, 1] = np.abs(tg[:, 1]) + 0.2
        cases = [(np.array([[12.0, h, 12.0]]), np.array([[0.0, 1.0, 0.0]])),
                 (np.array([[12.0, h, 11.7], [12.0, h, 12.3]]),
                  np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]))]
        for src, f in cases:
            got = g.point_forces(tg, src, f)
            ref = sum(blake.point_forces(tg, src + [i * lx, 0, k * lx], f)
                      for i in range(-2, 3) for k in range(-2, 3))
            assert np.abs(got - ref).max() <= 1e-3 * np.abs(ref).max()


def test_wide_slit_approaches_free_space():
    """Midplane, targets within 1.5 of the source: the walls' correction G − S is
    O(1/H) — it halves (±10 %) from H = 20 to H = 40 for a wall-normal force, and
    H·(G − S) at the source itself is the same at both H to 1e-4 (boxes 0.6 H
    wide, the same α: the two discrete problems differ; Stokes scaling says
    G(λx; λH) = G(x; H)/λ)."""
    offsets = np.random.default_rng(9).uniform(-1.5, 1.5, (20, 3))
    dev, self_part = [], []
    for hh in (20.0, 40.0):
        g = _wide(hh, 0.6 * hh)
        src = np.array([[0.3 * hh, hh / 2, 0.3 * hh]])
        tg = src + offsets
        f = np.array([[0.0, 1.0, 0.0]])
        got = g.point_forces(tg, src, f)
        ref = greens.free_space().point_forces(tg, src, f)
        dev.append(np.abs(got - ref).max() / np.abs(ref).max())
        self_part.append(hh * np.array([g.point_forces(src, src, np.eye(3)[[d]],
                                                       target_sources=np.array([0]))[0, d]
                                        for d in range(3)]))
    assert 1.8 <= dev[0] / dev[1] <= 2.2
    assert np.abs(self_part[0] - self_part[1]).max() <= 1e-4 * np.abs(self_part[1]).max()
    assert self_part[1][1] < 0          # the walls slow a wall-normal motion


# ---------------------------------------------------------------------- errors
def test_bad_input_is_a_clear_error():
    with pytest.raises(ValueError, match="half the period"):
        PeriodicSlit(2.0, H, 6.0, settings=SlitSettings(0.5, 8.0, 8.0, 8, 16, 8))
    with pytest.raises(ValueError, match="lz must be > 0"):
        PeriodicSlit(6.0, H, 0.0)
    with pytest.raises(ValueError, match="tolerance"):
        PeriodicSlit(6.0, H, 6.0, tol=0.5)
    coarse = SlitSettings.for_tolerance(LX, H, LZ, 1e-3)
    with pytest.raises(ValueError, match="slit nx = .* too coarse for tol 1e-06"):
        PeriodicSlit(LX, H, LZ, tol=1e-6, settings=coarse)
    import dataclasses

    with pytest.raises(ValueError, match="slit cutoff = .* too short"):
        PeriodicSlit(LX, H, LZ, tol=1e-3, settings=dataclasses.replace(coarse, cutoff=0.5))
    g = PeriodicSlit(LX, H, LZ, tol=1e-3)
    with pytest.raises(GeometryError, match="non-finite"):
        g.point_forces(np.array([[1.0, np.nan, 1.0]]), np.array([[1.0, 1.0, 1.0]]),
                       np.array([[1.0, 0.0, 0.0]]))
    with pytest.raises(GeometryError, match="outside the slit"):
        g.point_forces(np.array([[1.0, 1.0, 1.0]]), np.array([[1.0, -0.1, 1.0]]),
                       np.array([[1.0, 0.0, 0.0]]))


# ------------------------------------------------------------- capsule surfaces
def _sphere_mobility_ratio(g, nsub, center):
    """Area-mean velocity of a sphere under uniform x traction, slit over free space."""
    from bie import mesh
    from bie.quadrature import SingleLayer

    m = mesh.icosphere(nsub, center=center)
    w = mesh.node_areas(m.x, m.faces)
    f = np.zeros_like(m.x)
    f[:, 0] = 1.0
    free = SingleLayer(greens.free_space()).velocity(m.x, m.faces, f)[:, 0]
    (u,), _, _ = g.induced(SingleLayer(g), [(m.x, m.faces, f * w[:, None], f)], 1.0)
    return (w * u[:, 0]).sum() / (w * free).sum(), m, f, w


def test_sphere_on_the_midplane_follows_faxen():
    """Parallel mobility of a sphere on the midplane of H = 10.152 (2a/H = 0.197)
    against Faxén's series 1 − 1.004λ + 0.418λ³ + 0.21λ⁴ − 0.169λ⁵, λ = a/(H/2),
    within 0.5 %: boxes L = 30 and 40 extrapolated in 1/L² (a net force per box
    drives the Couette-like mean flow, and its strength falls as 1/(Lx Lz)).
    Uniform traction, the same mesh in free space divides out the discretisation
    error (measured with α = 1.2: nsub 2 +0.076 %, nsub 3 −0.016 %)."""
    hh = 10.152
    lam = 1.0 / (hh / 2)
    faxen = 1 - 1.004 * lam + 0.418 * lam**3 + 0.21 * lam**4 - 0.169 * lam**5
    ratios = []
    for L in (30.0, 40.0):
        g = PeriodicSlit(L, hh, L, settings=SlitSettings.for_tolerance(L, hh, L, 1e-4,
                                                                         alpha=1.2))
        ratios.append(_sphere_mobility_ratio(g, 2, (L / 2, hh / 2, L / 2))[0])
    c = (ratios[0] - ratios[1]) / (1 / 30.0**2 - 1 / 40.0**2)
    extrapolated = ratios[1] - c / 40.0**2
    assert c > 0                       # the periodic mean flow adds to the mobility
    assert abs(extrapolated / faxen - 1) <= 5e-3


def test_a_capsule_through_a_wall_is_named():
    from bie import mesh
    from bie.quadrature import SingleLayer

    g = PeriodicSlit(LX, H, LZ, tol=1e-3)
    ok = mesh.icosphere(1, center=(2.0, 2.5, 2.0))
    bad = mesh.icosphere(1, center=(4.0, 0.9, 4.0))
    surfaces = [(m.x, m.faces, np.zeros_like(m.x), np.zeros_like(m.x)) for m in (ok, bad)]
    with pytest.raises(GeometryError, match="capsule 1: a node at y = -0.1 is outside the slit"):
        g.induced(SingleLayer(g), surfaces, 1.0)


def test_surface_paths_agree():
    """SingleLayer(slit) (fixed-rule regular part) and the scene sum (nodal rule)
    agree to the O(h²) of their quadratures (≤ 2e-3 of the velocity)."""
    g = PeriodicSlit(LX, H, LZ, tol=1e-4)
    ratio, m, f, w = _sphere_mobility_ratio(g, 2, (2.0, 2.3, 3.0))
    from bie.quadrature import SingleLayer

    direct = SingleLayer(g).velocity(m.x, m.faces, f)
    (u,), _, _ = g.induced(SingleLayer(g), [(m.x, m.faces, f * w[:, None], f)], 1.0)
    assert 0.5 < ratio < 1.0
    assert np.abs(direct - u).max() <= 2e-3 * np.abs(u).max()


def test_near_wall_image_correction_removes_the_mesh_dependence():
    """A sphere 0.25 from a wall of a wide slit, force-free traction: slit − Blake is
    physics (the far wall, the periodic images) and must not depend on the mesh.  With
    the wall-image correction (``wall_gap`` 1 here, the near wall only) nsub 2 and 3 give
    the same sphere-mean slit − Blake (1.546e-3, 1.569e-3) to ≤ 5e-4 of the velocity
    (measured 1.0e-4); without it (wall_gap 0: the nodal rule takes the wall's image)
    they differ by ≥ 2e-3 (measured 3.3e-3: 2.56e-3 against 1.83e-3)."""
    from bie import mesh
    from bie.quadrature import SingleLayer

    L, hh = 16.0, 20.0
    settings = SlitSettings.for_tolerance(L, hh, L, 1e-4, alpha=1.2)
    slits = {gap: PeriodicSlit(L, hh, L, settings=settings, wall_gap=gap) for gap in (0.0, 1.0)}
    dev = {}
    for nsub in (2, 3):
        m = mesh.icosphere(nsub, center=(L / 2, 1.25, L / 2))
        w = mesh.node_areas(m.x, m.faces)
        n = m.x - m.x.mean(axis=0)
        f = np.stack([n[:, 1], n[:, 0], 0 * n[:, 0]], axis=1)
        ub = SingleLayer(greens.blake(0.0)).velocity(m.x, m.faces, f)
        for gap, g in slits.items():
            (u,), _, _ = g.induced(SingleLayer(g), [(m.x, m.faces, f * w[:, None], f)], 1.0)
            # compare the sphere-mean of slit − Blake (a mesh-independent physical number)
            dev[nsub, gap] = ((w[:, None] * (u - ub)).sum(0) / w.sum(), np.abs(ub).max())
    for gap, bound, cmp in ((1.0, 5e-4, "le"), (0.0, 2e-3, "ge")):
        (a, scale), (b, _) = dev[2, gap], dev[3, gap]
        change = np.abs(a - b).max() / scale
        assert (change <= bound) if cmp == "le" else (change >= bound), (gap, change)


def test_gather_grid_size_is_even_and_fft_friendly():
    """fft_size: the smallest even 5-smooth length ≥ n (74 = 2·37 becomes 80)."""
    from bie.slit.green import fft_size

    def smooth(m):
        for p in (2, 3, 5):
            while m % p == 0:
                m //= p
        return m == 1

    for n in (7.2, 37, 72.7, 121, 124):
        m = fft_size(n)
        assert m >= n and m % 2 == 0 and smooth(m)
        assert not any(k % 2 == 0 and smooth(k) for k in range(int(np.ceil(n)), m))
    assert fft_size(72.7) == 80
    g = PeriodicSlit(9.08, 10.15, 9.08, tol=1e-4)
    assert g._fine_shape == (80, 80) and (g.settings.nx, g.settings.nz) == (40, 40)


def test_density_sets_the_cutoff_at_a_fixed_neighbour_count():
    from bie.slit.green import NEIGHBOURS, screening_width

    beta = screening_width(1e-4)
    L, hh = 30.0, 10.0
    for rho, expect in ((1.0, (NEIGHBOURS / (4 * np.pi / 3)) ** (1 / 3)),  # within the bounds
                        (1e-3, 0.25 * L),                                # capped: quarter period
                        (1e3, 1.2)):                                     # floored at 1.2a
        s = SlitSettings.for_tolerance(L, hh, L, 1e-4, density=rho)
        assert s.cutoff == pytest.approx(expect, rel=1e-12)
        assert s.alpha == pytest.approx(beta / expect, rel=1e-12)
    # without a density: the old rule (cutoff 2a at most)
    assert SlitSettings.for_tolerance(L, hh, L, 1e-4).cutoff == pytest.approx(2.0)
    for bad in (0.0, -1.0, np.nan):
        with pytest.raises(ValueError, match="density"):
            SlitSettings.for_tolerance(L, hh, L, 1e-4, density=bad)


def test_one_capsule_with_the_density_cutoff_keeps_the_tolerance():
    """One nsub-1 capsule near a wall: the density rule picks a long cutoff (a quarter
    period) and a coarse grid; the velocities stay within the tolerance of a tight solve."""
    from bie.capsule import Capsule
    from bie.flows import SimpleShear
    from bie.scenes.base import Scene

    L, hh = 12.0, 2 / 0.197
    cap = Capsule.sphere(1, 0.2, (L / 2, 1.3, L / 2))
    c = cap.x.mean(axis=0)
    x = [c + (cap.x - c) * [1.1, 0.9, 1.0]]       # deformed: membrane forces ≠ 0
    g = PeriodicSlit(L, hh, L, tol=1e-4, density=cap.x.shape[0] / (L * L * hh))
    assert g.settings.cutoff == pytest.approx(0.25 * L)
    u = Scene([cap], SimpleShear(), g).velocities(x)[0]
    ref = Scene([cap], SimpleShear(), PeriodicSlit(L, hh, L, tol=1e-8)).velocities(x)[0]
    scale = np.abs(ref - SimpleShear().velocity(x[0])).max()
    assert np.abs(u - ref).max() <= 1e-4 * scale


def test_a_global_field_held_for_the_step_is_reused_until_the_next_step():
    """global_per_step: the later evaluations of a step gather the field of its first (forces
    changed, the velocity changes only by the local part and corrections); begin_step drops it.
    Off, every evaluation is the full one."""
    from bie import mesh
    from bie.quadrature import SingleLayer

    m = mesh.icosphere(1, center=(3.0, 2.5, 3.0))
    w = mesh.node_areas(m.x, m.faces)
    f = np.zeros_like(m.x)
    f[:, 0] = 1.0

    def u(g, scale):
        (v,), _, _ = g.induced(SingleLayer(g), [(m.x, m.faces, scale * f * w[:, None], scale * f)], 1.0)
        return v

    full = PeriodicSlit(LX, H, LZ, tol=1e-4)
    held = PeriodicSlit(LX, H, LZ, tol=1e-4, global_per_step=True)
    calls = []
    original = held.global_field
    held.global_field = lambda *a, **k: calls.append(1) or original(*a, **k)
    held.begin_step()
    assert np.array_equal(u(held, 1.0), u(full, 1.0)) and len(calls) == 1
    # the same field with twice the forces: the global part of the first, the rest doubled
    second = u(held, 2.0)
    assert len(calls) == 1 and not np.allclose(second, u(full, 2.0), rtol=1e-3)
    assert np.allclose(second - u(full, 1.0), u(full, 2.0) - u(full, 1.0) - held.gather(
        original(m.x, f * w[:, None]), m.x) / (8 * np.pi), atol=1e-12)
    held.begin_step()
    assert np.allclose(u(held, 2.0), u(full, 2.0), rtol=0, atol=1e-14) and len(calls) == 2


def _smooth_pairs_np(x, f, offs, pairs, alpha):
    """The own and near smooth flow by its definition: every surface's own S_g sum (the node
    itself S_g(0)) and, for every listed (i, j, shift), j's image acting on i's nodes."""
    out = np.zeros_like(x)
    blocks = [slice(offs[k], offs[k + 1]) for k in range(len(offs) - 1)]
    for b in blocks:
        for t in range(b.start, b.stop):
            out[t] += np.sum([KS.smooth_dot(*(x[t] - x[s]), *f[s], alpha)
                              for s in range(b.start, b.stop)], axis=0)
    for i, j, shift in pairs:
        for t in range(blocks[i].start, blocks[i].stop):
            out[t] += np.sum([KS.smooth_dot(*(x[t] - shift - x[s]), *f[s], alpha)
                              for s in range(blocks[j].start, blocks[j].stop)], axis=0)
    return out


@pytest.mark.parametrize("threads", [1, 2])
def test_the_near_smooth_flow_is_the_sum_of_smooth_dot(threads):
    """The slit's own and near smooth flow (smooth_pairs: each mutual pair's factors once for
    both, the own surface's node pairs once) against its definition, with a pair listed one way
    only, a partner's periodic image, S_g(0) and node pairs beyond the table: the table's
    linear interpolation in r² within 1e-7 of S_g(0), the exact factors beyond it."""
    import numba

    rng = np.random.default_rng(3)
    sizes = [30, 25, 20, 15]
    offs = np.concatenate([[0], np.cumsum(sizes)])
    x = np.concatenate([c + rng.normal(size=(m, 3)) for c, m in
                        zip(([3.0, 4.0, 3.0], [5.5, 4.2, 3.5], [8.6, 4.0, 3.0], [3.0, 4.0, 15.0]),
                            sizes)])
    f = rng.normal(size=x.shape)
    L = 10.0
    pairs = [(0, 1, np.zeros(3)), (1, 0, np.zeros(3)),
             (0, 2, np.array([-L, 0.0, 0.0])), (2, 0, np.array([L, 0.0, 0.0])),   # an image
             (1, 3, np.zeros(3))]                        # one way only, beyond the table
    g = PeriodicSlit(LX, H, LZ, tol=1e-4)
    old = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        got = g._near_smooth(x, f, offs, pairs)
    finally:
        numba.set_num_threads(old)
    ref = _smooth_pairs_np(x, f, offs, pairs, g.settings.alpha)
    sg0 = 4 * g.settings.alpha / np.sqrt(np.pi)
    assert np.abs(got - ref).max() <= 1e-7 * sg0 * np.abs(f).sum()
    # the check can fail: the one-way pair summed both ways is seen on surface 3
    twice = _smooth_pairs_np(x, f, offs, pairs + [(3, 1, np.zeros(3))], g.settings.alpha)
    assert np.abs(got - twice)[offs[3]:].max() > 1e-4 * np.abs(ref).max()


def test_holding_the_far_part_sums_the_own_and_near_smooth_flow_at_every_stage():
    """held_part "far": the first evaluation of a step is the full one; a later one holds the
    global part less the free-space smooth flow of each surface's own and near partners' forces,
    which it sums with the stage's forces: a pair whose forces double moves by the full
    evaluation's change less only the held far part's (the explicit route of the sums).
    Unknown parts are refused."""
    from bie import mesh
    from bie.quadrature import SingleLayer

    caps = [mesh.icosphere(1, center=c) for c in ((3.0, 2.5, 3.0), (5.3, 2.8, 3.2))]
    w = [mesh.node_areas(m.x, m.faces) for m in caps]
    f = [np.zeros_like(m.x) for m in caps]
    f[0][:, 0], f[1][:, 1] = 1.0, -0.5

    def u(g, scale):
        surf = [(m.x, m.faces, scale * fi * wi[:, None], scale * fi) for m, fi, wi in zip(caps, f, w)]
        return np.concatenate(g.induced(SingleLayer(g), surf, 1.0)[0]), surf

    full = PeriodicSlit(LX, H, LZ, tol=1e-4)
    held = PeriodicSlit(LX, H, LZ, tol=1e-4, global_per_step=True, held_part="far")
    held._one_image_near = lambda *a: False      # the explicit sums (the next test: the rest)
    held.begin_step()
    first, surf1 = u(held, 1.0)
    assert np.array_equal(first, u(full, 1.0)[0])
    assert len(held._held_pairs) == 2                              # the pair, both ways
    second, surf2 = u(held, 2.0)
    xs = np.concatenate([m.x for m in caps])
    fn = np.concatenate([s[2] for s in surf1])
    offs = np.array([0, caps[0].x.shape[0], xs.shape[0]])
    far1 = full.gather(full.global_field(xs, fn), xs) - full._near_smooth(xs, fn, offs, held._held_pairs)
    want = u(full, 2.0)[0] - u(full, 1.0)[0] - far1 / (8 * np.pi)   # the held far part lags
    assert np.allclose(second - first, want, rtol=0, atol=1e-12)
    assert not np.allclose(second, u(full, 2.0)[0], rtol=1e-3)
    with pytest.raises(ValueError, match="held_part"):
        PeriodicSlit(LX, H, LZ, tol=1e-4, held_part="near")


def test_a_later_stage_of_a_far_hold_leaves_out_the_near_nodal_sums_that_cancel():
    """In a box where a near pair is one image (periods above cutoff + far gap + two
    diameters), a later stage of a far hold leaves the own and near pairs' nodal sums out of the
    local sum, the smooth sum and the corrections: their S_l + S_g − S is zero within the cutoff
    and −S_l beyond it.  It equals the explicit sums plus that S_l beyond the cutoff (the GGEM's
    own truncation) to rounding, its S_g taken exactly; the explicit route is what a box too
    small takes."""
    from bie import mesh
    from bie.quadrature import SingleLayer

    lx, h, lz = 10.0, 5.0, 10.0
    # radius 0.95: no node pair sits at the cutoff 2 itself, where rounding decides the side
    caps = [mesh.icosphere(1, radius=0.95, center=c)
            for c in ((3.0, 2.5, 3.0), (5.3, 2.8, 3.2), (8.0, 1.6, 8.0))]
    w = [mesh.node_areas(m.x, m.faces) for m in caps]
    rng = np.random.default_rng(5)
    f = [rng.normal(size=m.x.shape) for m in caps]

    def u(g, scale):
        surf = [(m.x, m.faces, scale * fi * wi[:, None], scale * fi) for m, fi, wi in zip(caps, f, w)]
        return np.concatenate(g.induced(SingleLayer(g), surf, 1.0)[0]), surf

    def later_stage(g):
        g.begin_step()
        u(g, 1.0)
        return u(g, 2.0)

    fast = PeriodicSlit(lx, h, lz, tol=1e-4, global_per_step=True, held_part="far")
    explicit = PeriodicSlit(lx, h, lz, tol=1e-4, global_per_step=True, held_part="far")
    explicit._one_image_near = lambda *a: False
    got, surf = later_stage(fast)
    want, _ = later_stage(explicit)
    pairs = fast._held_pairs
    assert len(pairs) == 2 and {(i, j) for i, j, _ in pairs} == {(0, 1), (1, 0)}
    # −S_l beyond the cutoff over the own and near node pairs, which the explicit route keeps
    rc, alpha = fast.settings.cutoff, fast.settings.alpha
    offs = np.concatenate([[0], np.cumsum([m.x.shape[0] for m in caps])])
    beyond = np.zeros((offs[-1], 3))
    for i, j, shift in [(k, k, np.zeros(3)) for k in range(len(caps))] + list(pairs):
        for a, xt in enumerate(caps[i].x):
            for xsrc, fs in zip(caps[j].x + shift, surf[j][2]):
                r = xt - xsrc
                if np.linalg.norm(r) >= rc:
                    beyond[offs[i] + a] -= KS.screened_dot(*r, *fs, alpha)
    assert np.abs(beyond).max() > 1e-6 * np.abs(want).max()         # the check can fail
    # the explicit route's S_g comes from its r² table (7e-7 of S_g(0)); the fast route's
    # cancels exactly, so the explicit sum is taken with the exact factors for the comparison
    xs = np.concatenate([m.x for m in caps])
    fn = np.concatenate([c[2] for c in surf])
    table_error = (_smooth_pairs_np(xs, fn, offs, pairs, alpha)
                   - explicit._near_smooth(xs, fn, offs, pairs)) / (8 * np.pi)
    assert np.abs(got - (want + table_error - beyond / (8 * np.pi))).max() <= 1e-12 * np.abs(want).max()


def test_holding_all_but_the_own_surface_refreshes_its_quadratures_and_extrapolates_the_rest():
    """held_part "others": the first evaluation of a step is the full one; a later one is the
    held velocity (the first's, less each surface's own Stokeslet quadrature and the image
    quadrature of a wall within ``refresh_wall_gap``) plus those quadratures with the stage's
    forces: doubling one surface's forces moves the other surface not at all, and itself by
    those quadratures' change only (the farther wall's image is held).  A step that follows
    the last (its start the last's end) extrapolates the held part to the stage's time by its
    change since the last step's first evaluation; a step that does not, holds it."""
    from bie import mesh
    from bie.greens import BlakeWall
    from bie.quadrature import SingleLayer

    caps = [mesh.icosphere(1, center=c) for c in ((3.0, 1.5, 3.0), (5.3, 2.8, 3.2))]
    w = [mesh.node_areas(m.x, m.faces) for m in caps]
    rng = np.random.default_rng(7)
    f = [rng.normal(size=m.x.shape) for m in caps]

    def surfaces(scale0):
        return [(m.x, m.faces, s * fi * wi[:, None], s * fi)
                for m, fi, wi, s in zip(caps, f, w, (scale0, 1.0))]

    def u(g, scale0):
        return g.induced(SingleLayer(g), surfaces(scale0), 1.0)[0]

    def own(g, scale0):
        """Surface 0's own Stokeslet and near wall's image quadratures (with the 1/8π)."""
        x, faces, _, tr = surfaces(scale0)[0]
        stokes = g._stokeslet_layer(SingleLayer(g).options)
        rule = stokes.rule(x, faces, tr)
        img = np.zeros_like(x)
        BlakeWall(0.0).add_regular(rule, x, img)
        return stokes.layer(rule) + img / (8 * np.pi)

    full = PeriodicSlit(LX, H, LZ, tol=1e-4)
    held = PeriodicSlit(LX, H, LZ, tol=1e-4, global_per_step=True, held_part="others")
    assert caps[0].x[:, 1].min() < held.refresh_wall_gap < H - caps[0].x[:, 1].max()
    held.begin_step(0.0, 0.1)
    first = u(held, 1.0)
    assert all(np.array_equal(a, b) for a, b in zip(first, u(full, 1.0)))
    held.begin_stage(0.05)
    later = u(held, 2.0)
    assert np.allclose(later[1], first[1], rtol=0, atol=1e-13)      # held, the step's first
    assert np.allclose(later[0] - first[0], own(full, 2.0) - own(full, 1.0), rtol=0, atol=1e-13)
    assert not np.allclose(later[0], u(full, 2.0)[0], rtol=1e-3)    # the rest lags
    # the next step follows: its held part moves at the rate of its change over the last step
    held.begin_step(0.1, 0.1)
    second = u(held, 2.0)
    assert all(np.array_equal(a, b) for a, b in zip(second, u(full, 2.0)))
    held.begin_stage(0.04)
    rate = (second[1] - first[1]) / 0.1
    assert np.allclose(u(held, 2.0)[1], second[1] + 0.04 * rate, rtol=0, atol=1e-13)
    # a surface whose refreshed walls change (surface 0 leaves wall 0's gap) has no rate for
    # that step; the other keeps its own
    held.refresh_wall_gap = 0.1
    held.begin_step(0.2, 0.1)
    u(held, 1.0)
    assert not np.any(held._slope[0]) and np.any(held._slope[1])
    # a step that does not follow (a restart elsewhere) holds it
    held.refresh_wall_gap = PeriodicSlit.refresh_wall_gap
    held.begin_step(0.5, 0.1)
    u(held, 1.0)
    held.begin_stage(0.04)
    assert np.allclose(u(held, 1.0)[1], u(full, 1.0)[1], rtol=0, atol=1e-13)
