"""Numba kernels of the periodic-slit Green's function (GGEM), flat functions on plain arrays.

The equations are in :mod:`bie.slit.green`; each kernel has a plain-NumPy (or scipy)
reference in ``tests/bie/slit/test_green.py`` (``*_np``, the brute-force local sum) that
the tests compare it with.  Point forces F_s at x_s,
targets x_t; the box is periodic in x (length ``lx``) and z (``lz``); the
walls are y = 0 and y = ``h``.  Kernels return 8πμ u, the normalisation of
:mod:`bie.greens`.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from .._kernels import (bucket_order, jit, jit_inline, jit_parallel, jit_sum, jit_sum_inline,
                        jit_sum_parallel)

_SQRT_PI = math.sqrt(math.pi)


# --------------------------------------------------------------- local kernels
@jit_inline
def screened_dot(rx, ry, rz, fx, fy, fz, alpha):
    """S_l(r)·f, the Stokeslet screened by the modified Gaussian (r > 0).

    S_l = (δ/r + r r/r³) erfc(αr) − (2α/√π)(δ − r r/r²) e^{−α²r²}.
    """
    r2 = rx * rx + ry * ry + rz * rz
    r = math.sqrt(r2)
    ec = math.erfc(alpha * r) / r
    g = 2.0 * alpha / _SQRT_PI * math.exp(-alpha * alpha * r2)
    a = ec - g
    b = (ec + g) * (rx * fx + ry * fy + rz * fz) / r2
    return a * fx + b * rx, a * fy + b * ry, a * fz + b * rz


@jit_inline
def screened_dot_table(rx, ry, rz, fx, fy, fz, tab, ih):
    """S_l(r)·f from the cubic Hermite table of :func:`bie.slit.green.screened_table` (r > 0).

    S_l·f = (P(r)/r) f + (Q(r)/r³)(r·f) r with P = erfc(αr) − r g, Q = erfc(αr) + r g,
    g = (2α/√π) e^{−α²r²}: row i of ``tab`` holds P, h P', Q, h Q' at r = i h (h = 1/ih).
    No erfc or exp per pair (the local sum's cost); agrees with :func:`screened_dot` to
    ~1e-14 relative (tested).
    """
    r = math.sqrt(rx * rx + ry * ry + rz * rz)
    u = r * ih
    i = int(u)
    t = u - i
    s = 1.0 - t
    h00 = (1.0 + 2.0 * t) * s * s
    h10 = t * s * s
    h01 = t * t * (3.0 - 2.0 * t)
    h11 = -t * t * s
    p = h00 * tab[i, 0] + h10 * tab[i, 1] + h01 * tab[i + 1, 0] + h11 * tab[i + 1, 1]
    q = h00 * tab[i, 2] + h10 * tab[i, 3] + h01 * tab[i + 1, 2] + h11 * tab[i + 1, 3]
    ir = 1.0 / r
    a = p * ir
    b = q * ir * ir * ir * (rx * fx + ry * fy + rz * fz)
    return a * fx + b * rx, a * fy + b * ry, a * fz + b * rz


@jit_inline
def smooth_factors(r2, alpha):
    """The radial factors (a, b) of S_g(r)·f = a f + b (r·f) r at r² = ``r2``.

    S_g = δ [erf(αr)/r + (2α/√π) e^{−α²r²}] + (r r/r²)[erf(αr)/r − (2α/√π) e^{−α²r²}],
    regular at r = 0 (S_g(0) = 4α/√π δ); below αr = 0.2 the r r term is its series
    (2α³/√π) Σ_n (−1)^{n+1} 2n x^{2n−2}/(n!(2n+1)), x = αr, which has no cancellation.
    """
    x2 = alpha * alpha * r2
    c = 2.0 * alpha / _SQRT_PI
    e = math.exp(-x2)
    if x2 < 0.04:
        # erf(x)/x·√π/2 = Σ (−1)^n x^{2n}/(n!(2n+1)); both sums to x^12
        s_erf = 1.0 - x2 / 3.0 + x2 * x2 / 10.0 - x2 ** 3 / 42.0 + x2 ** 4 / 216.0 \
            - x2 ** 5 / 1320.0 + x2 ** 6 / 9360.0
        a = c * (s_erf + e)
        b = c * alpha * alpha * (2.0 / 3.0 - 0.4 * x2 + x2 * x2 / 7.0 - x2 ** 3 / 27.0
                                 + x2 ** 4 / 132.0 - x2 ** 5 / 780.0)
    else:
        r = math.sqrt(r2)
        ef = math.erf(alpha * r) / r
        a = ef + c * e
        b = (ef - c * e) / r2
    return a, b


@jit_inline
def smooth_dot(rx, ry, rz, fx, fy, fz, alpha):
    """S_g(r)·f = (S − S_l)(r)·f, the free-space flow of the modified Gaussian force
    (:func:`smooth_factors`)."""
    a, b = smooth_factors(rx * rx + ry * ry + rz * rz, alpha)
    b *= rx * fx + ry * fy + rz * fz
    return a * fx + b * rx, a * fy + b * ry, a * fz + b * rz


@jit
def smooth_table(alpha, s_max, intervals):
    """(a, b) of :func:`smooth_factors` at r² = i s_max/intervals, i = 0 … intervals + 1: both
    are analytic in r², so linear interpolation in r² needs no square root, erf or exp."""
    tab = np.empty((intervals + 2, 2))
    ds = s_max / intervals
    for i in range(intervals + 2):
        tab[i, 0], tab[i, 1] = smooth_factors(i * ds, alpha)
    return tab


@jit_sum_inline
def _smooth_factors_at(r2, alpha, tab, ids, n_tab):
    """(a, b) of S_g at r²: from ``tab`` within its range (linear in r²), else computed."""
    u = r2 * ids
    i = int(u)
    if i < n_tab:
        w = u - i
        return (tab[i, 0] + w * (tab[i + 1, 0] - tab[i, 0]),
                tab[i, 1] + w * (tab[i + 1, 1] - tab[i, 1]))
    return smooth_factors(r2, alpha)


@jit_sum_parallel
def smooth_pairs(x, f, offs, pi, pj, shift, both, alpha, tab, ids, chunks, out):
    """out[chunk] += the free-space smooth flow S_g of surface blocks on surface blocks.

    Surface k is the rows offs[k]:offs[k+1] of the nodes ``x`` and forces ``f``.  For pair p
    (i = pi[p], j = pj[p], j's image at x_j + shift[p]): the nodes of i get
    Σ_{s∈j} S_g(x_t − x_s − shift)·F_s and, where ``both[p]``, the nodes of j get those of i
    through the same S_g (S_g is even: S_g(−r) = S_g(r)), each factor computed once.  A pair
    (i, i) with zero shift is a surface's own flow: each node pair once, the node itself
    S_g(0)·F_t.  No images, no cutoff; within the range of ``tab`` (:func:`smooth_table`,
    ``ids`` = intervals/s_max) its factors are interpolated linearly in r², beyond it computed
    (:func:`smooth_factors`).  Pairs are dealt to ``chunks`` private outputs ``out[c]``
    (their sum is the flow), so that threads never write the same row.
    """
    n_tab = tab.shape[0] - 2
    n_pairs = pi.shape[0]
    for c in numba.prange(chunks):
        o = out[c]
        for p in range(c, n_pairs, chunks):
            i = pi[p]
            j = pj[p]
            sx = shift[p, 0]
            sy = shift[p, 1]
            sz = shift[p, 2]
            own = i == j and sx == 0.0 and sy == 0.0 and sz == 0.0
            sym = both[p] or own
            for t in range(offs[i], offs[i + 1]):
                tx = x[t, 0] - sx
                ty = x[t, 1] - sy
                tz = x[t, 2] - sz
                ftx = f[t, 0]
                fty = f[t, 1]
                ftz = f[t, 2]
                ux = 0.0
                uy = 0.0
                uz = 0.0
                s1 = t if own else offs[j + 1]
                for s in range(offs[j], s1):
                    rx = tx - x[s, 0]
                    ry = ty - x[s, 1]
                    rz = tz - x[s, 2]
                    r2 = rx * rx + ry * ry + rz * rz
                    a, b = _smooth_factors_at(r2, alpha, tab, ids, n_tab)
                    fsx = f[s, 0]
                    fsy = f[s, 1]
                    fsz = f[s, 2]
                    bs = b * (rx * fsx + ry * fsy + rz * fsz)
                    ux += a * fsx + bs * rx
                    uy += a * fsy + bs * ry
                    uz += a * fsz + bs * rz
                    if sym:
                        bt = b * (rx * ftx + ry * fty + rz * ftz)
                        o[s, 0] += a * ftx + bt * rx
                        o[s, 1] += a * fty + bt * ry
                        o[s, 2] += a * ftz + bt * rz
                if own:
                    a0 = tab[0, 0]
                    ux += a0 * ftx
                    uy += a0 * fty
                    uz += a0 * ftz
                o[t, 0] += ux
                o[t, 1] += uy
                o[t, 2] += uz


@jit_inline
def screened_image_dot(rx, ry, rz, hh, fx, fy, fz, alpha):
    """I_l·F: the Blake (1971) image system of the screened Stokeslet S_l, wall y' = 0.

    Primed coordinates: the wall at y' = 0, the fluid above it, the source at
    height ``hh``; R = (rx, ry, rz) = x' − x'*, with x'* the mirror image of the
    source, so ry = y' + hh; g = M F, M = diag(1, −1, 1).  Blake's construction
    applied to S_l instead of S,

        I_l = −S_l(R)·F + hh² ∇²S_l(R)·g − 2 hh g_k ∂_k S_l,iy(R),

    decays like e^{−α²R²}; S_l + I_l = G_Blake − G_Blake^g, with G_Blake^g the
    flow of the Gaussian-smoothed Stokeslet and its smoothed images, so its
    wall values are smooth.  With S_l = A δ + B̃ R R (B̃ = B/R²),
    ∇²S_l = (A'' + 2A'/R + 2B̃) δ + (B̃'' + 6B̃'/R) R R and
    g_k ∂_k S_l,iy = (A'/R)(g·R) δ_iy + (B̃'/R)(g·R) R_i R_y + B̃ (g_i R_y + R_i g_y).
    """
    r2 = rx * rx + ry * ry + rz * rz
    r = math.sqrt(r2)
    a2 = alpha * alpha
    c = 2.0 * alpha / _SQRT_PI
    e = math.exp(-a2 * r2)
    ec = math.erfc(alpha * r)
    E = ec / r
    E1 = -c * e / r - ec / r2
    E2 = 2.0 * c * a2 * e + 2.0 * c * e / r2 + 2.0 * ec / (r2 * r)
    A = E - c * e
    A1 = E1 + 2.0 * c * a2 * r * e
    A2 = E2 + 2.0 * c * a2 * e - 4.0 * c * a2 * a2 * r2 * e
    B = E + c * e
    B1 = E1 - 2.0 * c * a2 * r * e
    B2 = E2 - 2.0 * c * a2 * e + 4.0 * c * a2 * a2 * r2 * e
    Bt = B / r2
    Bt1 = B1 / r2 - 2.0 * B / (r2 * r)
    Bt2 = B2 / r2 - 4.0 * B1 / (r2 * r) + 6.0 * B / (r2 * r2)
    gx = fx
    gy = -fy
    gz = fz
    rf = rx * fx + ry * fy + rz * fz
    rg = rx * gx + ry * gy + rz * gz
    # −S_l(R) F
    ux = -(A * fx + Bt * rx * rf)
    uy = -(A * fy + Bt * ry * rf)
    uz = -(A * fz + Bt * rz * rf)
    # hh² ∇²S_l(R) g
    la = hh * hh * (A2 + 2.0 * A1 / r + 2.0 * Bt)
    lb = hh * hh * (Bt2 + 6.0 * Bt1 / r) * rg
    ux += la * gx + lb * rx
    uy += la * gy + lb * ry
    uz += la * gz + lb * rz
    # −2 hh g_k ∂_k S_l,iy(R)
    d1 = A1 / r * rg
    d2 = Bt1 / r * rg * ry
    m = -2.0 * hh
    ux += m * (d2 * rx + Bt * (gx * ry + rx * gy))
    uy += m * (d1 + d2 * ry + Bt * (gy * ry + ry * gy))
    uz += m * (d2 * rz + Bt * (gz * ry + rz * gy))
    return ux, uy, uz


@jit_inline
def _wrap(d, length, inv):
    """Minimum image of a periodic separation (``inv`` = 1/length: no division per pair)."""
    return d - length * math.floor(d * inv + 0.5)


# ------------------------------------------------------------------- cell list
@jit_inline
def _into_box(x, length, nc):
    """(x wrapped into the period, its cell of nc) from one arithmetic, which :func:`cell_sort`
    files by and the local sum places by (its cell shifts rely on the two agreeing): a point
    that rounds onto the period's end is in cell 0, its coordinate just below 0, not ``length``."""
    f = x / length - math.floor(x / length)
    c = int(math.floor(f * nc))
    if c >= nc:
        c -= nc
        f -= 1.0
    return f * length, c


@jit
def cell_sort(points, lx, lz, h, ncx, ncy, ncz, start, order):
    """Counting sort of ``points`` into ncx × ncy × ncz cells of the box.

    ``start`` (ncx·ncy·ncz + 1) gets the offsets, ``order`` the point indices
    sorted by cell; x and z are wrapped into the box (:func:`_into_box`, which the
    local sum places the points by), y is clipped to [0, h].
    """
    n = points.shape[0]
    cell = np.empty(n, dtype=np.int64)
    for p in range(n):
        cx = _into_box(points[p, 0], lx, ncx)[1]
        cz = _into_box(points[p, 2], lz, ncz)[1]
        cy = min(max(int(math.floor(points[p, 1] / h * ncy)), 0), ncy - 1)
        cell[p] = (cx * ncy + cy) * ncz + cz
    bucket_order(cell, start, order)


@jit_sum_inline
def _segment(k0, k1, tx, ty, tz, sx, sz, wrapx, wrapz, lx, lz, ilx, ilz, xs, fs, order, me,
             rc2, near_wall, h, rci2, alpha, tab, ih, skip_on, skip_row, sowner):
    """The local sum's terms of the sorted sources k0..k1 (one run of cells), shifted by
    (sx, 0, sz), or wrapped to the minimum image pair by pair where the stencil spans a period.
    With ``skip_on``, a source whose owner ``sowner[k]`` is marked in the target owner's
    ``skip_row`` gives its wall images only, not S_l."""
    ax = 0.0
    ay = 0.0
    az = 0.0
    for k in range(k0, k1):
        rx = tx - xs[0, k] - sx
        if wrapx:
            rx = _wrap(rx, lx, ilx)
        ry = ty - xs[1, k]
        rz = tz - xs[2, k] - sz
        if wrapz:
            rz = _wrap(rz, lz, ilz)
        rxz = rx * rx + rz * rz
        if near_wall:
            # the screened images in the walls of a source near them
            sy = xs[1, k]
            ryb = ty + sy
            if rxz + ryb * ryb < rci2:
                ux, uy, uz = screened_image_dot(rx, ryb, rz, sy, fs[0, k], fs[1, k], fs[2, k],
                                                alpha)
                ax += ux
                ay += uy
                az += uz
            ryt = 2.0 * h - ty - sy
            if rxz + ryt * ryt < rci2:
                ux, uy, uz = screened_image_dot(rx, ryt, rz, h - sy, fs[0, k], -fs[1, k],
                                                fs[2, k], alpha)
                ax += ux
                ay -= uy
                az += uz
        r2 = rxz + ry * ry
        if r2 >= rc2:
            continue
        if skip_on and skip_row[sowner[k]]:
            continue
        if r2 == 0.0 and order[k] == me:
            continue            # the own source: its regular limit is added by the caller
        ux, uy, uz = screened_dot_table(rx, ry, rz, fs[0, k], fs[1, k], fs[2, k], tab, ih)
        ax += ux
        ay += uy
        az += uz
    return ax, ay, az


@jit_sum_parallel
def screened_sum(targets, tsource, sources, forces, start, order, ncx, ncy, ncz,
                 lx, lz, h, alpha, rc, images, rci, w, wi, tab, ih, towner, sowner, skip, out):
    """out[t] = Σ_s [S_l(x_t − x_s) + I_l]·F_s over the minimum images within ``rc``.

    With ``images``, a source within ``rci`` of a wall adds the screened image
    system I_l of that wall (:func:`screened_image_dot`) where the target is
    within ``rci`` of its mirror image (I_l decays more slowly than S_l: its
    doublet and dipole carry powers of αR); both are then near the same wall,
    so the stencil of ``wi`` cells about a target near a wall (cells of
    at least rci/wi) holds its image partners too, and only such a target can
    have image partners (the mirror of a source is farther than the target's
    own distance to the wall).

    Cell lists: a target visits the cells within ``w`` of its own (cells of at
    least rc/w; a periodic direction with fewer cells is not visited twice),
    ``wi`` near a wall.  The sources are first copied in cell order and by
    component, so that a cell's sources are contiguous in memory.  A source
    that *is* the target (``tsource[t] == s``) contributes the regular limit
    (S_l − S)(0)·F_s = −(4α/√π) F_s instead of its singular Stokeslet.  S_l comes
    from the table ``tab`` (spacing 1/``ih``, :func:`screened_dot_table`).

    Owners (``towner`` of the targets, −1: none; ``sowner`` of the sources) and ``skip``
    (owners × owners, at least 1 × 1) leave out S_l, and the own source's limit, between a
    target and the sources of every owner its row of ``skip`` marks (their wall images stay).
    """
    rc2 = rc * rc
    rci2 = rci * rci
    ilx = 1.0 / lx
    ilz = 1.0 / lz
    self_coef = 4.0 * alpha / _SQRT_PI
    n = sources.shape[0]
    xs = np.empty((3, n))
    fs = np.empty((3, n))
    so = np.empty(n, dtype=np.int64)
    for k in range(n):
        s = order[k]
        so[k] = sowner[s]
        xs[0, k] = _into_box(sources[s, 0], lx, ncx)[0]
        xs[1, k] = sources[s, 1]
        xs[2, k] = _into_box(sources[s, 2], lz, ncz)[0]
        for d in range(3):
            fs[d, k] = forces[s, d]
    for t in numba.prange(targets.shape[0]):
        tx, cx = _into_box(targets[t, 0], lx, ncx)
        ty = targets[t, 1]
        tz, cz = _into_box(targets[t, 2], lz, ncz)
        near_wall = images and (ty < rci or h - ty < rci)
        wt = wi if near_wall else w
        # a stencil spanning a period visits each cell once, wrapping pair by pair
        wrapx = 2 * wt + 1 > ncx
        wrapz = 2 * wt + 1 > ncz
        cy = min(max(int(math.floor(ty / h * ncy)), 0), ncy - 1)
        me = tsource[t]
        ax = 0.0
        ay = 0.0
        az = 0.0
        row = skip[max(towner[t], 0)]
        skip_t = towner[t] >= 0
        if me >= 0 and not (skip_t and row[towner[t]]):
            ax -= self_coef * forces[me, 0]
            ay -= self_coef * forces[me, 1]
            az -= self_coef * forces[me, 2]
        x0, x1 = (0, ncx - 1) if wrapx else (cx - wt, cx + wt)
        y0 = max(cy - wt, 0)
        y1 = min(cy + wt, ncy - 1)
        # the z cells of a column are contiguous in the sorted sources: one run of them, or two
        # where the stencil crosses the period (each with its shift)
        z0, z1 = (0, ncz - 1) if wrapz else (cz - wt, cz + wt)
        for jx in range(x0, x1 + 1):
            ix = jx % ncx
            sx = 0.0 if wrapx else lx * math.floor(jx / ncx)
            for iy in range(y0, y1 + 1):
                base = (ix * ncy + iy) * ncz
                # the run's parts: below the period, inside it, above it
                for part in range(3):
                    if part == 0:
                        a = z0
                        b = min(z1, -1)
                        sz = -lz
                    elif part == 1:
                        a = max(z0, 0)
                        b = min(z1, ncz - 1)
                        sz = 0.0
                    else:
                        a = max(z0, ncz)
                        b = z1
                        sz = lz
                    if b < a:
                        continue
                    k0 = start[base + a - (part - 1) * ncz]
                    k1 = start[base + b - (part - 1) * ncz + 1]
                    ux, uy, uz = _segment(k0, k1, tx, ty, tz, sx, sz, wrapx, wrapz, lx, lz,
                                          ilx, ilz, xs, fs, order, me, rc2, near_wall, h, rci2,
                                          alpha, tab, ih, skip_t, row, so)
                    ax += ux
                    ay += uy
                    az += uz
        out[t, 0] = ax
        out[t, 1] = ay
        out[t, 2] = az


# ------------------------------------------------------- spreading and gathering
@jit_inline
def _window(c, support, h, n, a2, idx, dd, q, e):
    """The periodic grid points (spacing h, n of them) within ``support`` of c:
    their indices, offsets (ascending), α²·offset² and e^{−α²·offset²}; returns how many."""
    i0 = int(math.floor((c - support) / h)) + 1
    k = 0
    for m in range(idx.shape[0]):
        d = (i0 + m) * h - c
        if abs(d) > support:
            continue
        idx[k] = (i0 + m) % n
        dd[k] = d
        q[k] = a2 * d * d
        e[k] = math.exp(-q[k])
        k += 1
    return k


@jit
def spread(sources, forces, alpha, lx, lz, nx, nz, ygrid, support, grid):
    """grid[d, i, j, k] += Σ_s F_s,d g(x_ijk − x_s) with the modified Gaussian.

    g(r) = α³π^{−3/2} e^{−α²r²}(5/2 − α²r²), summed over the periodic images in
    x and z, truncated at |r| ≤ ``support`` (a ball: the separable factors are
    computed on the cube, the z-range of each (x, y) pair cut to the ball),
    evaluated exactly at the grid points (uniform in x and z, ``ygrid`` in y).
    ``grid`` (3, nx, ny, nz) is added to.
    """
    hx = lx / nx
    hz = lz / nz
    a2 = alpha * alpha
    norm = alpha ** 3 / math.pi ** 1.5
    wx_n = 2 * int(math.ceil(support / hx)) + 1
    wz_n = 2 * int(math.ceil(support / hz)) + 1
    ny = ygrid.shape[0]
    ix = np.empty(wx_n, dtype=np.int64)
    dx = np.empty(wx_n)
    ex = np.empty(wx_n)
    qx = np.empty(wx_n)
    iz = np.empty(wz_n, dtype=np.int64)
    dz = np.empty(wz_n)
    ez = np.empty(wz_n)
    qz = np.empty(wz_n)
    ey = np.empty(ny)
    qy = np.empty(ny)
    s2 = a2 * support * support
    for s in range(sources.shape[0]):
        sy = sources[s, 1]
        nwx = _window(sources[s, 0], support, hx, nx, a2, ix, dx, qx, ex)
        nwz = _window(sources[s, 2], support, hz, nz, a2, iz, dz, qz, ez)
        for j in range(ny):
            d = ygrid[j] - sy
            qy[j] = a2 * d * d
            ey[j] = math.exp(-qy[j]) if abs(d) <= support else 0.0
        fx = forces[s, 0] * norm
        fy = forces[s, 1] * norm
        fz = forces[s, 2] * norm
        # the kept z offsets are dz[0] + b·hz, ascending: a ball |r| ≤ support is a b-range
        dz0 = dz[0]
        for a in range(nwx):
            i = ix[a]
            for j in range(ny):
                exy = ex[a] * ey[j]
                if exy == 0.0:
                    continue
                rem = s2 - qx[a] - qy[j]
                if rem < 0.0:
                    continue               # outside the ball of radius support
                qxy = 2.5 - qx[a] - qy[j]
                zl = math.sqrt(rem) / alpha
                b0 = max(0, int(math.ceil((-zl - dz0) / hz)))
                b1 = min(nwz - 1, int(math.floor((zl - dz0) / hz)))
                for b in range(b0, b1 + 1):
                    w = exy * ez[b] * (qxy - qz[b])
                    k = iz[b]
                    grid[0, i, j, k] += fx * w
                    grid[1, i, j, k] += fy * w
                    grid[2, i, j, k] += fz * w


@jit
def spread_images(sources, forces, alpha, lx, lz, nx, nz, ygrid, support, h, rc, grid):
    """Add the smoothed image force densities of the sources within ``rc`` of a wall.

    The image system of a Stokeslet F at height hh above a wall is a Stokeslet
    −F, a Stokeslet doublet and a source dipole at the mirror point x*
    (Blake 1971); smoothed by g, as the local part subtracts them, their force
    density (primed coordinates of the wall, g' = M F') is

        d'(x) = −F' g(r) + hh² g' ∇²g(r) − 2 hh e_y (g'·∇g(r)),  r = x' − x'*,

    with ∇g = −2α² N e^{−α²r²} r (7/2 − α²r²) and
    ∇²g = N α² (−21 + 24α²r² − 4α⁴r⁴) e^{−α²r²}, N = α³π^{−3/2}.  Its tails
    reach into the slit, so the global problem carries them.  The Gaussian
    factor is separable (1-D exponentials per source), the polynomial not.
    """
    hx = lx / nx
    hz = lz / nz
    a2 = alpha * alpha
    norm = alpha ** 3 / math.pi ** 1.5
    wx_n = 2 * int(math.ceil(support / hx)) + 1
    wz_n = 2 * int(math.ceil(support / hz)) + 1
    ny = ygrid.shape[0]
    ix = np.empty(wx_n, dtype=np.int64)
    ex = np.empty(wx_n)
    ddx = np.empty(wx_n)
    qx = np.empty(wx_n)
    iz = np.empty(wz_n, dtype=np.int64)
    ez = np.empty(wz_n)
    ddz = np.empty(wz_n)
    qz = np.empty(wz_n)
    jy = np.empty(ny, dtype=np.int64)
    ey = np.empty(ny)
    ddy = np.empty(ny)
    for s in range(sources.shape[0]):
        for side in range(2):
            sigma = 1.0 if side == 0 else -1.0
            wall = 0.0 if side == 0 else h
            hh = sigma * (sources[s, 1] - wall)
            if hh >= rc:
                continue
            fpx = forces[s, 0]
            fpy = sigma * forces[s, 1]
            fpz = forces[s, 2]
            gpx = fpx
            gpy = -fpy
            gpz = fpz
            nwx = _window(sources[s, 0], support, hx, nx, a2, ix, ddx, qx, ex)
            nwz = _window(sources[s, 2], support, hz, nz, a2, iz, ddz, qz, ez)
            nwy = 0
            for j in range(ny):
                d = sigma * (ygrid[j] - wall) + hh          # y' − y'*, y'* = −hh
                if d <= support:
                    jy[nwy] = j
                    ddy[nwy] = d
                    ey[nwy] = norm * math.exp(-a2 * d * d)
                    nwy += 1
            h2 = hh * hh
            for a in range(nwx):
                i = ix[a]
                dx = ddx[a]
                for c in range(nwy):
                    j = jy[c]
                    dy = ddy[c]
                    exy = ex[a] * ey[c]
                    qxy = dx * dx + dy * dy
                    gxy = gpx * dx + gpy * dy
                    for b in range(nwz):
                        dz = ddz[b]
                        e = exy * ez[b]
                        r2 = a2 * (qxy + dz * dz)
                        g0 = e * (2.5 - r2)
                        c2 = h2 * a2 * e * (-21.0 + 24.0 * r2 - 4.0 * r2 * r2)
                        gr = -2.0 * a2 * e * (3.5 - r2) * (gxy + gpz * dz)
                        k = iz[b]
                        grid[0, i, j, k] += -fpx * g0 + c2 * gpx
                        grid[1, i, j, k] += sigma * (-fpy * g0 + c2 * gpy - 2.0 * hh * gr)
                        grid[2, i, j, k] += -fpz * g0 + c2 * gpz


@jit_parallel
def spread_chunks(sources, forces, alpha, lx, lz, nx, nz, ygrid, support, h, rci, isupport,
                  images, grids):
    """:func:`spread` (and :func:`spread_images`) of contiguous chunks of the sources
    into private grids[c], in parallel."""
    nc = grids.shape[0]
    n = sources.shape[0]
    for c in numba.prange(nc):
        a = c * n // nc
        b = (c + 1) * n // nc
        spread(sources[a:b], forces[a:b], alpha, lx, lz, nx, nz, ygrid, support, grids[c])
        if images:
            spread_images(sources[a:b], forces[a:b], alpha, lx, lz, nx, nz, ygrid, isupport,
                          h, rci, grids[c])


@jit
def lagrange_weights(t, p, w):
    """Weights of the p-point Lagrange interpolant on unit-spaced nodes 0..p−1 at t."""
    for a in range(p):
        v = 1.0
        for b in range(p):
            if b != a:
                v *= (t - b) / (a - b)
        w[a] = v


@jit_sum_parallel
def gather(u, targets, lx, lz, ygrid, ybw, p, out):
    """out[t] = u(x_t): p-point Lagrange in x and z (periodic), barycentric in y.

    ``u`` (3, nx, nz, ny) on the grid (y last, contiguous for the y sums);
    ``ybw`` the barycentric weights of the Chebyshev–Lobatto nodes ``ygrid``
    (exact at a node).  The sums over y are reductions: the reassociating
    setting (:data:`bie._kernels.jit_sum_parallel`) vectorises them.
    """
    nx = u.shape[1]
    nz = u.shape[2]
    ny = u.shape[3]
    hx = lx / nx
    hz = lz / nz
    for t in numba.prange(targets.shape[0]):
        wx = np.empty(p)
        wz = np.empty(p)
        wy = np.empty(ny)
        fx = targets[t, 0] / hx
        fz = targets[t, 2] / hz
        i0 = int(math.floor(fx)) - (p // 2 - 1)
        k0 = int(math.floor(fz)) - (p // 2 - 1)
        lagrange_weights(fx - i0, p, wx)
        lagrange_weights(fz - k0, p, wz)
        y = targets[t, 1]
        hit = -1
        den = 0.0
        for j in range(ny):
            d = y - ygrid[j]
            if d == 0.0:
                hit = j
                break
            wy[j] = ybw[j] / d
            den += wy[j]
        if hit >= 0:
            for j in range(ny):
                wy[j] = 0.0
            wy[hit] = 1.0
        else:
            for j in range(ny):
                wy[j] /= den
        ax = 0.0
        ay = 0.0
        az = 0.0
        for a in range(p):
            i = (i0 + a) % nx
            for b in range(p):
                k = (k0 + b) % nz
                w = wx[a] * wz[b]
                sx = 0.0
                sy = 0.0
                sz = 0.0
                for j in range(ny):
                    sx += wy[j] * u[0, i, k, j]
                    sy += wy[j] * u[1, i, k, j]
                    sz += wy[j] * u[2, i, k, j]
                ax += w * sx
                ay += w * sy
                az += w * sz
        out[t, 0] = ax
        out[t, 1] = ay
        out[t, 2] = az


# ------------------------------------------- the remainder table of one capsule (bie.slit.remainder_table)
@jit
def cheb_basis(x, nodes, weights, out):
    """out[n, a] = ℓ_a(x_n): the Lagrange polynomials of the points ``nodes`` at x, in the
    barycentric form with ``weights`` (for first-kind Chebyshev points (−1)^a sin((2a+1)π/2p),
    Berrut & Trefethen 2004); exact at a node."""
    p = nodes.shape[0]
    for n in range(x.shape[0]):
        hit = -1
        den = 0.0
        for a in range(p):
            d = x[n] - nodes[a]
            if d == 0.0:
                hit = a
                break
            w = weights[a] / d
            out[n, a] = w
            den += w
        if hit >= 0:
            for a in range(p):
                out[n, a] = 0.0
            out[n, hit] = 1.0
        else:
            for a in range(p):
                out[n, a] /= den


@jit_sum_inline
def table_moments(bx, by, bz, f, out):
    """out[((d p + e) p + g) 3 + j] = Σ_n bx[n, d] by[n, e] bz[n, g] F[n, j] (the sources'
    moments, flat)."""
    p = bx.shape[1]
    out[:] = 0.0
    for n in range(f.shape[0]):
        f0 = f[n, 0]
        f1 = f[n, 1]
        f2 = f[n, 2]
        for d in range(p):
            for e in range(p):
                w = bx[n, d] * by[n, e]
                k = 3 * p * (d * p + e)
                for g in range(p):
                    v = w * bz[n, g]
                    out[k + 3 * g] += v * f0
                    out[k + 3 * g + 1] += v * f1
                    out[k + 3 * g + 2] += v * f2


@jit_sum_inline
def table_evaluate(bx, by, bz, v, out):
    """out[n, i] = Σ_abc bx[n, a] by[n, b] bz[n, c] v[((a p + b) p + c) 3 + i] (the targets'
    values)."""
    p = bx.shape[1]
    for n in range(out.shape[0]):
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        for a in range(p):
            for b in range(p):
                w = bx[n, a] * by[n, b]
                k = 3 * p * (a * p + b)
                for c in range(p):
                    q = w * bz[n, c]
                    s0 += q * v[k + 3 * c]
                    s1 += q * v[k + 3 * c + 1]
                    s2 += q * v[k + 3 * c + 2]
        out[n, 0] = s0
        out[n, 1] = s1
        out[n, 2] = s2


@jit_sum_inline
def matvec(m, x, out):
    """out = m @ x (a dense product without BLAS, whose threads would spin, see bie.slit.grid_stokes)."""
    for i in range(m.shape[0]):
        s = 0.0
        for j in range(m.shape[1]):
            s += m[i, j] * x[j]
        out[i] = s


@jit_sum
def table_apply(bx, by, bz, f, m, tx, ty, tz, out):
    """Σ_s T(x_t, x_s)·F_s through the table: moments of the sources (basis bx, by, bz),
    the table's matrix, the targets' basis tx, ty, tz (the sums' setting: the kernels it
    inlines keep their vectorised reductions only under it)."""
    mom = np.empty(m.shape[1])
    table_moments(bx, by, bz, f, mom)
    v = np.empty(m.shape[0])
    matvec(m, mom, v)
    table_evaluate(tx, ty, tz, v, out)
