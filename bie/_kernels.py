"""Numba kernels of the boundary-integral solver (flat functions on plain arrays).

Every kernel here has a plain-NumPy reference in the module of its concept
(``greens``, ``quadrature``, ``membrane``) and a test comparing the two.
Kernels are compiled with ``cache=True``: each workflow job is a new process
and recompiling in every one would cost more than many of the jobs.

Green's functions are kept apart from the quadrature loops: the Stokeslet
layer (``stokeslet_layer``: Duffy, adaptive and fixed rules) is the singular
part every geometry shares; a geometry adds its regular remainder with its own
kernel (``blake_image_layer`` for the Blake 1971 image system, integrated with
the adaptive rule about the mirror image of the target).  The geometry objects
in ``greens`` choose which kernels they call; no kernel asks for a geometry.
The shared low-level rules (``_subtri_rule``, ``_adaptive``) take the integrand
id ``STOKESLET`` or ``BLAKE_IMAGE``, a compile-time constant at each call site.
"""
from __future__ import annotations

import math

import numba
import numpy as np

#: the one decorator setting shared by every kernel
jit = numba.njit(cache=True, fastmath=False, error_model="numpy")
jit_inline = numba.njit(cache=True, fastmath=False, error_model="numpy", inline="always")
jit_parallel = numba.njit(cache=True, fastmath=False, error_model="numpy", parallel=True)
#: the same setting for the kernels whose work is a flat sum over many sources: it lets
#: LLVM reassociate the sums (and fuse multiply-adds), which is what vectorises those
#: loops (4-7× on AVX2, measured); results move at the level of rounding (~1e-15 relative)
_SUM_MATH = {"reassoc", "contract"}
jit_sum = numba.njit(cache=True, fastmath=_SUM_MATH, error_model="numpy")
jit_sum_inline = numba.njit(cache=True, fastmath=_SUM_MATH, error_model="numpy",
                            inline="always")
jit_sum_parallel = numba.njit(cache=True, fastmath=_SUM_MATH, error_model="numpy",
                              parallel=True)

#: integrand ids of the shared rules (constants at every call site)
STOKESLET = 0
BLAKE_IMAGE = 1


# ------------------------------------------------------------ Green's functions
@jit_inline
def stokeslet_dot(rx, ry, rz, fx, fy, fz):
    """S(r)·f with r = x − x_s."""
    r2 = rx * rx + ry * ry + rz * rz
    ir = 1.0 / math.sqrt(r2)
    ir3 = ir * ir * ir
    rf = (rx * fx + ry * fy + rz * fz) * ir3
    return fx * ir + rx * rf, fy * ir + ry * rf, fz * ir + rz * rf


@jit_inline
def blake_image_dot(x, y, z, sx, sy, sz, fx, fy, fz, wall):
    """(G_Blake − S)·f: the image system of a source at (sx, sy, sz) above y = wall.

    With h = sy − wall, R = x − x_s* (x_s* the mirror image), g = M f,
    M = diag(1, −1, 1):
    u = −S(R)f + 2h² [g/R³ − 3R(R·g)/R⁵]
        − 2h [−e_y (R·g)/R³ + (g R_y + R g_y)/R³ − 3 R R_y (R·g)/R⁵].
    """
    h = sy - wall
    rx = x - sx
    ry = (y - wall) + h
    rz = z - sz
    gx, gy, gz = fx, -fy, fz
    r2 = rx * rx + ry * ry + rz * rz
    ir = 1.0 / math.sqrt(r2)
    ir3 = ir * ir * ir
    ir5 = ir3 * ir * ir
    rf = rx * fx + ry * fy + rz * fz
    rg = rx * gx + ry * gy + rz * gz
    # −S(R) f
    ux = -(fx * ir + rx * rf * ir3)
    uy = -(fy * ir + ry * rf * ir3)
    uz = -(fz * ir + rz * rf * ir3)
    # 2h² P(R) g  (source dipole)
    c2 = 2.0 * h * h
    ux += c2 * (gx * ir3 - 3.0 * rx * rg * ir5)
    uy += c2 * (gy * ir3 - 3.0 * ry * rg * ir5)
    uz += c2 * (gz * ir3 - 3.0 * rz * rg * ir5)
    # −2h g_k ∂_k S_iy(R)  (Stokeslet doublet)
    c1 = -2.0 * h
    t = 3.0 * ry * rg * ir5
    ux += c1 * ((gx * ry + rx * gy) * ir3 - rx * t)
    uy += c1 * (-rg * ir3 + (gy * ry + ry * gy) * ir3 - ry * t)
    uz += c1 * ((gz * ry + rz * gy) * ir3 - rz * t)
    return ux, uy, uz


@jit
def stokeslet_apply_pairs(x0, xs, f, out):
    """out[p] = S(x0[p] − xs[p])·f[p] for paired points (used by tests)."""
    for p in range(x0.shape[0]):
        ux, uy, uz = stokeslet_dot(x0[p, 0] - xs[p, 0], x0[p, 1] - xs[p, 1],
                                   x0[p, 2] - xs[p, 2], f[p, 0], f[p, 1], f[p, 2])
        out[p, 0] = ux
        out[p, 1] = uy
        out[p, 2] = uz


@jit
def blake_apply_pairs(wall, x0, xs, f, out):
    """out[p] = G_Blake(x0[p], xs[p])·f[p] for paired points (used by tests)."""
    for p in range(x0.shape[0]):
        ux, uy, uz = stokeslet_dot(x0[p, 0] - xs[p, 0], x0[p, 1] - xs[p, 1],
                                   x0[p, 2] - xs[p, 2], f[p, 0], f[p, 1], f[p, 2])
        vx, vy, vz = blake_image_dot(x0[p, 0], x0[p, 1], x0[p, 2], xs[p, 0], xs[p, 1],
                                     xs[p, 2], f[p, 0], f[p, 1], f[p, 2], wall)
        out[p, 0] = ux + vx
        out[p, 1] = uy + vy
        out[p, 2] = uz + vz


@jit_sum_inline
def _stokeslet_sum(tx, ty, tz, xt, ft, s0, s1):
    """Σ_{s0 ≤ s < s1} S(t − x_s)·f_s over sources stored by component, xt = (3, S), ft = (3, S).

    The layout and the reassociation of :data:`jit_sum_inline` let LLVM vectorise the loop.
    """
    ax = 0.0
    ay = 0.0
    az = 0.0
    for s in range(s0, s1):
        ux, uy, uz = stokeslet_dot(tx - xt[0, s], ty - xt[1, s], tz - xt[2, s],
                                   ft[0, s], ft[1, s], ft[2, s])
        ax += ux
        ay += uy
        az += uz
    return ax, ay, az


@jit_sum_inline
def _blake_image_sum(wall, tx, ty, tz, xt, ft, s0, s1):
    """Σ_{s0 ≤ s < s1} (G_Blake − S)(t, x_s)·f_s, sources by component as in _stokeslet_sum."""
    ax = 0.0
    ay = 0.0
    az = 0.0
    for s in range(s0, s1):
        ux, uy, uz = blake_image_dot(tx, ty, tz, xt[0, s], xt[1, s], xt[2, s],
                                     ft[0, s], ft[1, s], ft[2, s], wall)
        ax += ux
        ay += uy
        az += uz
    return ax, ay, az


@jit_sum_parallel
def stokeslet_point_forces(targets, tsource, xs, fw, out):
    """out[t] = Σ_{s ≠ tsource[t]} S(targets[t] − xs[s])·fw[s] (point forces, no quadrature).

    ``tsource[t]``: the source that is the target itself (its singular term is
    left out), or −1.
    """
    xt = np.ascontiguousarray(xs.T)
    ft = np.ascontiguousarray(fw.T)
    n = xs.shape[0]
    for t in numba.prange(targets.shape[0]):
        me = tsource[t]
        tx = targets[t, 0]
        ty = targets[t, 1]
        tz = targets[t, 2]
        if 0 <= me < n:
            # two loops round the skipped source keep both free of a branch
            ax, ay, az = _stokeslet_sum(tx, ty, tz, xt, ft, 0, me)
            bx, by, bz = _stokeslet_sum(tx, ty, tz, xt, ft, me + 1, n)
            ax += bx
            ay += by
            az += bz
        else:
            ax, ay, az = _stokeslet_sum(tx, ty, tz, xt, ft, 0, n)
        out[t, 0] = ax
        out[t, 1] = ay
        out[t, 2] = az


@jit_sum_parallel
def blake_image_point_forces(wall, targets, xs, fw, out):
    """out[t] = Σ_s (G_Blake − S)(targets[t], xs[s])·fw[s]: the image part alone, regular
    at coincident points (the nodal-rule counterpart of ``blake_image_layer``)."""
    xt = np.ascontiguousarray(xs.T)
    ft = np.ascontiguousarray(fw.T)
    for t in numba.prange(targets.shape[0]):
        ax, ay, az = _blake_image_sum(wall, targets[t, 0], targets[t, 1], targets[t, 2],
                                      xt, ft, 0, xs.shape[0])
        out[t, 0] = ax
        out[t, 1] = ay
        out[t, 2] = az


@jit_sum_parallel
def blake_point_forces(wall, targets, xs, fw, out):
    """out[t] = Σ_s G_Blake(targets[t], xs[s])·fw[s] (point forces, no quadrature)."""
    xt = np.ascontiguousarray(xs.T)
    ft = np.ascontiguousarray(fw.T)
    n = xs.shape[0]
    for t in numba.prange(targets.shape[0]):
        tx = targets[t, 0]
        ty = targets[t, 1]
        tz = targets[t, 2]
        ax, ay, az = _stokeslet_sum(tx, ty, tz, xt, ft, 0, n)
        bx, by, bz = _blake_image_sum(wall, tx, ty, tz, xt, ft, 0, n)
        out[t, 0] = ax + bx
        out[t, 1] = ay + by
        out[t, 2] = az + bz


# ------------------------------------------------------------------ quadrature
@jit
def element_rule(x, f, faces, bary, w, qx, qf, cen, rad, area):
    """Fixed-rule quadrature points of every element.

    qx[e*Q + q] = Σ_k bary[q, k] x[faces[e, k]],
    qf[e*Q + q] = w[q] A_e Σ_k bary[q, k] f[faces[e, k]]  (weight·area·traction),
    plus element centroid, circumradius about the centroid and area.
    """
    nq = bary.shape[0]
    for e in range(faces.shape[0]):
        i0 = faces[e, 0]
        i1 = faces[e, 1]
        i2 = faces[e, 2]
        e1x = x[i1, 0] - x[i0, 0]
        e1y = x[i1, 1] - x[i0, 1]
        e1z = x[i1, 2] - x[i0, 2]
        e2x = x[i2, 0] - x[i0, 0]
        e2y = x[i2, 1] - x[i0, 1]
        e2z = x[i2, 2] - x[i0, 2]
        nx = e1y * e2z - e1z * e2y
        ny = e1z * e2x - e1x * e2z
        nz = e1x * e2y - e1y * e2x
        a = 0.5 * math.sqrt(nx * nx + ny * ny + nz * nz)
        area[e] = a
        r2max = 0.0
        for d in range(3):
            cen[e, d] = (x[i0, d] + x[i1, d] + x[i2, d]) / 3.0
        for k in range(3):
            i = faces[e, k]
            r2 = ((x[i, 0] - cen[e, 0]) ** 2 + (x[i, 1] - cen[e, 1]) ** 2
                  + (x[i, 2] - cen[e, 2]) ** 2)
            if r2 > r2max:
                r2max = r2
        rad[e] = math.sqrt(r2max)
        for q in range(nq):
            b0 = bary[q, 0]
            b1 = bary[q, 1]
            b2 = bary[q, 2]
            wa = w[q] * a
            for d in range(3):
                qx[e * nq + q, d] = b0 * x[i0, d] + b1 * x[i1, d] + b2 * x[i2, d]
                qf[e * nq + q, d] = wa * (b0 * f[i0, d] + b1 * f[i1, d] + b2 * f[i2, d])


@jit_inline
def _subtri_rule(which, wall, tx, ty, tz, pa, pb, pc, fa, fb, fc, area, bary, w):
    """Fixed rule on a flat sub-triangle (vertices pa, pb, pc; tractions fa, fb, fc).

    which = STOKESLET or BLAKE_IMAGE.
    """
    ax = 0.0
    ay = 0.0
    az = 0.0
    for q in range(bary.shape[0]):
        b0 = bary[q, 0]
        b1 = bary[q, 1]
        b2 = bary[q, 2]
        sx = b0 * pa[0] + b1 * pb[0] + b2 * pc[0]
        sy = b0 * pa[1] + b1 * pb[1] + b2 * pc[1]
        sz = b0 * pa[2] + b1 * pb[2] + b2 * pc[2]
        wa = w[q] * area
        gx = wa * (b0 * fa[0] + b1 * fb[0] + b2 * fc[0])
        gy = wa * (b0 * fa[1] + b1 * fb[1] + b2 * fc[1])
        gz = wa * (b0 * fa[2] + b1 * fb[2] + b2 * fc[2])
        if which == STOKESLET:
            ux, uy, uz = stokeslet_dot(tx - sx, ty - sy, tz - sz, gx, gy, gz)
        else:
            ux, uy, uz = blake_image_dot(tx, ty, tz, sx, sy, sz, gx, gy, gz, wall)
        ax += ux
        ay += uy
        az += uz
    return ax, ay, az


@jit_inline
def _adaptive(which, wall, tx, ty, tz, sing_x, sing_y, sing_z, xa, xb, xc, fa, fb, fc,
              area, bary, w, near, max_level, stack, pa, pb, pc, qa, qb, qc):
    """Adaptive subdivision of one element for a nearly singular point.

    The element (xa, xb, xc) is split into four, recursively, until each piece
    is farther than ``near`` times its circumradius from the singular point
    (sing_x, sing_y, sing_z) or ``max_level`` is reached; each piece then gets
    the fixed rule.  Pieces are held as barycentric (λ_b, λ_c) corners on an
    explicit stack (no recursion in numba).
    """
    ax = 0.0
    ay = 0.0
    az = 0.0
    # stack rows: level, (u, v) of three corners
    top = 0
    stack[0, 0] = 0.0
    stack[0, 1] = 0.0
    stack[0, 2] = 0.0
    stack[0, 3] = 1.0
    stack[0, 4] = 0.0
    stack[0, 5] = 0.0
    stack[0, 6] = 1.0
    top = 1
    while top > 0:
        top -= 1
        lev = stack[top, 0]
        u0 = stack[top, 1]
        v0 = stack[top, 2]
        u1 = stack[top, 3]
        v1 = stack[top, 4]
        u2 = stack[top, 5]
        v2 = stack[top, 6]
        for d in range(3):
            pa[d] = xa[d] + u0 * (xb[d] - xa[d]) + v0 * (xc[d] - xa[d])
            pb[d] = xa[d] + u1 * (xb[d] - xa[d]) + v1 * (xc[d] - xa[d])
            pc[d] = xa[d] + u2 * (xb[d] - xa[d]) + v2 * (xc[d] - xa[d])
        cx = (pa[0] + pb[0] + pc[0]) / 3.0
        cy = (pa[1] + pb[1] + pc[1]) / 3.0
        cz = (pa[2] + pb[2] + pc[2]) / 3.0
        r2 = max((pa[0] - cx) ** 2 + (pa[1] - cy) ** 2 + (pa[2] - cz) ** 2,
                 (pb[0] - cx) ** 2 + (pb[1] - cy) ** 2 + (pb[2] - cz) ** 2,
                 (pc[0] - cx) ** 2 + (pc[1] - cy) ** 2 + (pc[2] - cz) ** 2)
        d2 = (sing_x - cx) ** 2 + (sing_y - cy) ** 2 + (sing_z - cz) ** 2
        if d2 >= near * near * r2 or lev >= max_level:
            sub_area = area * abs((u1 - u0) * (v2 - v0) - (u2 - u0) * (v1 - v0))
            for d in range(3):
                qa[d] = fa[d] + u0 * (fb[d] - fa[d]) + v0 * (fc[d] - fa[d])
                qb[d] = fa[d] + u1 * (fb[d] - fa[d]) + v1 * (fc[d] - fa[d])
                qc[d] = fa[d] + u2 * (fb[d] - fa[d]) + v2 * (fc[d] - fa[d])
            ux, uy, uz = _subtri_rule(which, wall, tx, ty, tz, pa, pb, pc, qa, qb, qc,
                                      sub_area, bary, w)
            ax += ux
            ay += uy
            az += uz
        else:
            m01u = 0.5 * (u0 + u1)
            m01v = 0.5 * (v0 + v1)
            m12u = 0.5 * (u1 + u2)
            m12v = 0.5 * (v1 + v2)
            m20u = 0.5 * (u2 + u0)
            m20v = 0.5 * (v2 + v0)
            nl = lev + 1.0
            kids = ((u0, v0, m01u, m01v, m20u, m20v), (m01u, m01v, u1, v1, m12u, m12v),
                    (m20u, m20v, m12u, m12v, u2, v2), (m12u, m12v, m20u, m20v, m01u, m01v))
            for k in kids:
                stack[top, 0] = nl
                stack[top, 1] = k[0]
                stack[top, 2] = k[1]
                stack[top, 3] = k[2]
                stack[top, 4] = k[3]
                stack[top, 5] = k[4]
                stack[top, 6] = k[5]
                top += 1
    return ax, ay, az


@jit_inline
def _duffy(tx, ty, tz, xa, xb, xc, fa, fb, fc, area, gx, gw):
    """Stokeslet integral over a triangle whose vertex xa is the target (Duffy 1982).

    p(u, v) = xa + u (xb − xa) + u v (xc − xb), dS = 2A u du dv on [0, 1]²: the
    Jacobian u cancels the 1/r singularity and tensor Gauss–Legendre converges.
    """
    ax = 0.0
    ay = 0.0
    az = 0.0
    n = gx.shape[0]
    for i in range(n):
        u = gx[i]
        for j in range(n):
            v = gx[j]
            wt = gw[i] * gw[j] * 2.0 * area * u
            lb = u * (1.0 - v)
            lc = u * v
            la = 1.0 - u
            sx = la * xa[0] + lb * xb[0] + lc * xc[0]
            sy = la * xa[1] + lb * xb[1] + lc * xc[1]
            sz = la * xa[2] + lb * xb[2] + lc * xc[2]
            fx = wt * (la * fa[0] + lb * fb[0] + lc * fc[0])
            fy = wt * (la * fa[1] + lb * fb[1] + lc * fc[1])
            fz = wt * (la * fa[2] + lb * fb[2] + lc * fc[2])
            ux, uy, uz = stokeslet_dot(tx - sx, ty - sy, tz - sz, fx, fy, fz)
            ax += ux
            ay += uy
            az += uz
    return ax, ay, az


@jit_inline
def _gather(x, f, i0, i1, i2, xa, xb, xc, fa, fb, fc):
    """Copy the vertices and tractions of one element into scratch arrays."""
    for d in range(3):
        xa[d] = x[i0, d]
        xb[d] = x[i1, d]
        xc[d] = x[i2, d]
        fa[d] = f[i0, d]
        fb[d] = f[i1, d]
        fc[d] = f[i2, d]


@jit_inline
def _near_reach(cen, rad, near):
    """A ball (centre, radius) outside which no point is within ``near`` circumradii of
    any element: centre the mean centroid, radius max_e |cen_e − c| + near·rad_e."""
    ne = cen.shape[0]
    cx = 0.0
    cy = 0.0
    cz = 0.0
    for e in range(ne):
        cx += cen[e, 0]
        cy += cen[e, 1]
        cz += cen[e, 2]
    cx /= ne
    cy /= ne
    cz /= ne
    reach = 0.0
    for e in range(ne):
        d = math.sqrt((cen[e, 0] - cx) ** 2 + (cen[e, 1] - cy) ** 2 + (cen[e, 2] - cz) ** 2)
        reach = max(reach, d + near * rad[e])
    return cx, cy, cz, reach


@jit_sum_parallel
def stokeslet_layer(targets, tnode, x, f, faces, qx, qf, cen, rad, area,
                    bary, w, gx, gw, near, max_level, out):
    """out[t] = Σ_e ∫_e S(targets[t] − x)·f(x) dS(x)  (no 1/8π factor).

    Per element: Duffy when ``tnode[t]`` is one of its vertices, adaptive
    subdivision when the target is within ``near`` circumradii of its
    centroid, the precomputed fixed rule (qx, qf) otherwise.  The fixed rule
    of every element is summed first in one flat (vectorised) loop; the few
    singular and near elements then swap their fixed-rule term for the Duffy or
    adaptive one.  Their fixed-rule term is finite (no rule point is a vertex)
    and at most a few times the whole sum at the gaps the scenes allow, so the
    swap costs no accuracy worth counting (rounding, ~1e-15 relative).  A target
    of another surface beyond :func:`_near_reach` has no near element and skips
    the search.
    """
    nq = bary.shape[0]
    ne = faces.shape[0]
    near2 = near * near
    qxt = np.ascontiguousarray(qx.T)
    qft = np.ascontiguousarray(qf.T)
    bx, by, bz, reach = _near_reach(cen, rad, near)
    for t in numba.prange(targets.shape[0]):
        stack = np.empty((3 * max_level + 2, 7))
        sc = np.empty((12, 3))      # per-thread scratch: vertices, tractions, sub-triangles
        xa, xb, xc, fa, fb, fc = sc[0], sc[1], sc[2], sc[3], sc[4], sc[5]
        pa, pb, pc, qa, qb, qc = sc[6], sc[7], sc[8], sc[9], sc[10], sc[11]
        tx = targets[t, 0]
        ty = targets[t, 1]
        tz = targets[t, 2]
        my = tnode[t]
        ax, ay, az = _stokeslet_sum(tx, ty, tz, qxt, qft, 0, ne * nq)
        search = my >= 0 or (tx - bx) ** 2 + (ty - by) ** 2 + (tz - bz) ** 2 < reach * reach
        for e in range(ne if search else 0):
            i0 = faces[e, 0]
            i1 = faces[e, 1]
            i2 = faces[e, 2]
            d2 = (tx - cen[e, 0]) ** 2 + (ty - cen[e, 1]) ** 2 + (tz - cen[e, 2]) ** 2
            r2 = rad[e] * rad[e]
            if my >= 0 and (i0 == my or i1 == my or i2 == my):
                # rotate so that the singular vertex comes first (orientation kept)
                if i1 == my:
                    i0, i1, i2 = i1, i2, i0
                elif i2 == my:
                    i0, i1, i2 = i2, i0, i1
                _gather(x, f, i0, i1, i2, xa, xb, xc, fa, fb, fc)
                ux, uy, uz = _duffy(tx, ty, tz, xa, xb, xc, fa, fb, fc, area[e], gx, gw)
            elif d2 < near2 * r2:
                _gather(x, f, i0, i1, i2, xa, xb, xc, fa, fb, fc)
                ux, uy, uz = _adaptive(STOKESLET, 0.0, tx, ty, tz, tx, ty, tz, xa, xb, xc,
                                       fa, fb, fc, area[e], bary, w, near, max_level,
                                       stack, pa, pb, pc, qa, qb, qc)
            else:
                continue
            vx, vy, vz = _stokeslet_sum(tx, ty, tz, qxt, qft, e * nq, (e + 1) * nq)
            ax += ux - vx
            ay += uy - vy
            az += uz - vz
        out[t, 0] = ax
        out[t, 1] = ay
        out[t, 2] = az


@jit_sum_parallel
def blake_image_layer(wall, targets, x, f, faces, qx, qf, cen, rad, area,
                      bary, w, near, max_level, out):
    """out[t] += Σ_e ∫_e (G_Blake − S)(targets[t], x)·f(x) dS(x)  (no 1/8π).

    The image system is regular in the fluid but nearly singular when the
    target's mirror image (x, 2·wall − y, z) is close to an element: those
    elements get the adaptive rule about the mirror point, the others the
    precomputed fixed rule (summed over all elements first, as in
    :func:`stokeslet_layer`, the near ones then swapped; a mirror point beyond
    :func:`_near_reach` skips the search).
    """
    nq = bary.shape[0]
    ne = faces.shape[0]
    near2 = near * near
    qxt = np.ascontiguousarray(qx.T)
    qft = np.ascontiguousarray(qf.T)
    bx, by, bz, reach = _near_reach(cen, rad, near)
    for t in numba.prange(targets.shape[0]):
        stack = np.empty((3 * max_level + 2, 7))
        sc = np.empty((12, 3))      # per-thread scratch: vertices, tractions, sub-triangles
        xa, xb, xc, fa, fb, fc = sc[0], sc[1], sc[2], sc[3], sc[4], sc[5]
        pa, pb, pc, qa, qb, qc = sc[6], sc[7], sc[8], sc[9], sc[10], sc[11]
        tx = targets[t, 0]
        ty = targets[t, 1]
        tz = targets[t, 2]
        iy = 2.0 * wall - ty
        ax, ay, az = _blake_image_sum(wall, tx, ty, tz, qxt, qft, 0, ne * nq)
        search = (tx - bx) ** 2 + (iy - by) ** 2 + (tz - bz) ** 2 < reach * reach
        for e in range(ne if search else 0):
            d2i = (tx - cen[e, 0]) ** 2 + (iy - cen[e, 1]) ** 2 + (tz - cen[e, 2]) ** 2
            if d2i >= near2 * rad[e] * rad[e]:
                continue
            _gather(x, f, faces[e, 0], faces[e, 1], faces[e, 2], xa, xb, xc, fa, fb, fc)
            ux, uy, uz = _adaptive(BLAKE_IMAGE, wall, tx, ty, tz, tx, iy, tz, xa, xb, xc,
                                   fa, fb, fc, area[e], bary, w, near, max_level,
                                   stack, pa, pb, pc, qa, qb, qc)
            vx, vy, vz = _blake_image_sum(wall, tx, ty, tz, qxt, qft, e * nq, (e + 1) * nq)
            ax += ux - vx
            ay += uy - vy
            az += uz - vz
        out[t, 0] += ax
        out[t, 1] += ay
        out[t, 2] += az


# -------------------------------------------------------------------- membrane
@jit
def neo_hookean_forces(x, faces, dminv, a0, shear_modulus, forces):
    """Nodal forces −∂E/∂x of the discrete neo-Hookean energy; returns E.

    Per element, F = [x1 − x0, x2 − x0] Dm⁻¹ (3×2), C = FᵀF, J² = det C,
    W = (G/2)(tr C + 1/det C − 3), P = ∂W/∂F = G (F − F C⁻¹/det C),
    ∂E/∂[x1, x2] = A0 P Dm⁻ᵀ and ∂E/∂x0 = −(∂E/∂x1 + ∂E/∂x2).
    ``forces`` is overwritten.
    """
    forces[:, :] = 0.0
    energy = 0.0
    g = shear_modulus
    f0 = np.empty(3)
    f1 = np.empty(3)
    for e in range(faces.shape[0]):
        i0 = faces[e, 0]
        i1 = faces[e, 1]
        i2 = faces[e, 2]
        d00 = dminv[e, 0, 0]
        d01 = dminv[e, 0, 1]
        d10 = dminv[e, 1, 0]
        d11 = dminv[e, 1, 1]
        # F = Ds Dm^-1, Ds columns = edges
        for d in range(3):
            e1 = x[i1, d] - x[i0, d]
            e2 = x[i2, d] - x[i0, d]
            f0[d] = e1 * d00 + e2 * d10
            f1[d] = e1 * d01 + e2 * d11
        c00 = f0[0] * f0[0] + f0[1] * f0[1] + f0[2] * f0[2]
        c11 = f1[0] * f1[0] + f1[1] * f1[1] + f1[2] * f1[2]
        c01 = f0[0] * f1[0] + f0[1] * f1[1] + f0[2] * f1[2]
        det = c00 * c11 - c01 * c01
        energy += a0[e] * 0.5 * g * (c00 + c11 + 1.0 / det - 3.0)
        # C^-1 / det C = adj(C) / det²
        s = 1.0 / (det * det)
        i00 = c11 * s
        i11 = c00 * s
        i01 = -c01 * s
        for d in range(3):
            p0 = g * (f0[d] - (f0[d] * i00 + f1[d] * i01))
            p1 = g * (f1[d] - (f0[d] * i01 + f1[d] * i11))
            # H = A0 P Dm^-T
            h1 = a0[e] * (p0 * d00 + p1 * d01)
            h2 = a0[e] * (p0 * d10 + p1 * d11)
            forces[i1, d] -= h1
            forces[i2, d] -= h2
            forces[i0, d] += h1 + h2
    return energy


@jit
def dihedral_bending_forces(x, hinges, theta0, kb, forces):
    """Nodal forces −∂E/∂x of the dihedral bending energy, added to ``forces``; returns E.

    Hinge h = (a, b, c, d): edge a→b as it runs in triangle (a, b, c), wing d
    of the neighbour (b, a, d).  With E = b − a, N1 = (c − a)×(c − b),
    N2 = (d − b)×(d − a) (outward normals of the two triangles) and the
    signed angle θ = atan2((n1×n2)·Ê, n1·n2), the energy of the hinge is
    kb (1 − cos(θ − θ0)) and ∂θ/∂x (Bridson, Marino & Fedkiw 2003) is
    u_c = −|E| N1/|N1|², u_d = −|E| N2/|N2|²,
    u_a = −[(c − b)·Ê N1/|N1|² + (d − b)·Ê N2/|N2|²],
    u_b = +[(c − a)·Ê N1/|N1|² + (d − a)·Ê N2/|N2|²].
    """
    energy = 0.0
    for h in range(hinges.shape[0]):
        ia = hinges[h, 0]
        ib = hinges[h, 1]
        ic = hinges[h, 2]
        idd = hinges[h, 3]
        ex = x[ib, 0] - x[ia, 0]
        ey = x[ib, 1] - x[ia, 1]
        ez = x[ib, 2] - x[ia, 2]
        el = math.sqrt(ex * ex + ey * ey + ez * ez)
        tx = ex / el
        ty = ey / el
        tz = ez / el
        # N1 = (c − a) × (c − b)
        pax = x[ic, 0] - x[ia, 0]
        pay = x[ic, 1] - x[ia, 1]
        paz = x[ic, 2] - x[ia, 2]
        pbx = x[ic, 0] - x[ib, 0]
        pby = x[ic, 1] - x[ib, 1]
        pbz = x[ic, 2] - x[ib, 2]
        n1x = pay * pbz - paz * pby
        n1y = paz * pbx - pax * pbz
        n1z = pax * pby - pay * pbx
        # N2 = (d − b) × (d − a)
        qbx = x[idd, 0] - x[ib, 0]
        qby = x[idd, 1] - x[ib, 1]
        qbz = x[idd, 2] - x[ib, 2]
        qax = x[idd, 0] - x[ia, 0]
        qay = x[idd, 1] - x[ia, 1]
        qaz = x[idd, 2] - x[ia, 2]
        n2x = qby * qaz - qbz * qay
        n2y = qbz * qax - qbx * qaz
        n2z = qbx * qay - qby * qax
        s1 = n1x * n1x + n1y * n1y + n1z * n1z
        s2 = n2x * n2x + n2y * n2y + n2z * n2z
        l1 = math.sqrt(s1)
        l2 = math.sqrt(s2)
        cos_t = (n1x * n2x + n1y * n2y + n1z * n2z) / (l1 * l2)
        cx = n1y * n2z - n1z * n2y
        cy = n1z * n2x - n1x * n2z
        cz = n1x * n2y - n1y * n2x
        sin_t = (cx * tx + cy * ty + cz * tz) / (l1 * l2)
        th = math.atan2(sin_t, cos_t) - theta0[h]
        energy += kb * (1.0 - math.cos(th))
        # F = −kb sin(θ − θ0) ∂θ/∂x
        g = -kb * math.sin(th)
        w1 = 1.0 / s1
        w2 = 1.0 / s2
        ca_ = -(pbx * tx + pby * ty + pbz * tz)      # −(c − b)·Ê
        da_ = -(qbx * tx + qby * ty + qbz * tz)      # −(d − b)·Ê
        cb_ = pax * tx + pay * ty + paz * tz         # (c − a)·Ê
        db_ = qax * tx + qay * ty + qaz * tz         # (d − a)·Ê
        forces[ic, 0] += g * (-el * w1 * n1x)
        forces[ic, 1] += g * (-el * w1 * n1y)
        forces[ic, 2] += g * (-el * w1 * n1z)
        forces[idd, 0] += g * (-el * w2 * n2x)
        forces[idd, 1] += g * (-el * w2 * n2y)
        forces[idd, 2] += g * (-el * w2 * n2z)
        forces[ia, 0] += g * (ca_ * w1 * n1x + da_ * w2 * n2x)
        forces[ia, 1] += g * (ca_ * w1 * n1y + da_ * w2 * n2y)
        forces[ia, 2] += g * (ca_ * w1 * n1z + da_ * w2 * n2z)
        forces[ib, 0] += g * (cb_ * w1 * n1x + db_ * w2 * n2x)
        forces[ib, 1] += g * (cb_ * w1 * n1y + db_ * w2 * n2y)
        forces[ib, 2] += g * (cb_ * w1 * n1z + db_ * w2 * n2z)
    return energy


# ------------------------------------------------------------------- cell lists
@jit
def bucket_order(cell, start, order):
    """Counting sort of points by their cell index ``cell`` (0 … len(start) − 2): ``start``
    gets each cell's offset (start[c]:start[c+1]), ``order`` the point indices cell by cell."""
    start[:] = 0
    for p in range(cell.shape[0]):
        start[cell[p] + 1] += 1
    for c in range(start.shape[0] - 1):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    for p in range(cell.shape[0]):
        order[fill[cell[p]]] = p
        fill[cell[p]] += 1


# ------------------------------------------------------------------- repulsion
@jit_inline
def _neighbour_cell(c, o, n, wrap):
    """Cell c + o of n in one direction: wrapped where periodic, else −1 beyond the ends."""
    j = c + o
    if wrap:
        return j % n
    return j if 0 <= j < n else -1


@jit
def close_pairs(pts, owner, d0, px, pz, periodic):
    """Node pairs (i < j) of different owners nearer than ``d0``, minimum image in x and z
    (periods ``px``, ``pz``) where ``periodic``; shape (P, 2), the order of a cell sweep.

    Cell list of cells ≥ d0 (so a pair is in neighbouring cells), no more than about two per
    point across the points' extent; a periodic direction of fewer than 3 cells is one cell
    (its neighbours would repeat).  Reference: ``scipy.spatial.cKDTree.query_pairs``
    (:func:`bie.repulsion.node_tree`)."""
    n = pts.shape[0]
    lo = np.empty(3)
    ext = np.empty(3)
    nc = np.empty(3, dtype=np.int64)
    for d in range(3):
        lo[d] = pts[:, d].min()
        ext[d] = pts[:, d].max() - lo[d]
    if periodic:
        lo[0] = 0.0
        lo[2] = 0.0
        ext[0] = px
        ext[2] = pz
    # cells of at least d0, enlarged until there are at most about 2 per point (sweeping
    # empty cells would cost more than the pairs)
    size = d0
    for _ in range(64):
        total = 1
        for d in range(3):
            nc[d] = max(1, int(ext[d] / size))
            if periodic and d != 1 and nc[d] < 3:
                nc[d] = 1
            total *= nc[d]
        if total <= max(2 * n, 27):
            break
        size *= 1.25
    cell = np.empty(n, dtype=np.int64)
    ci = np.empty((n, 3), dtype=np.int64)
    for p in range(n):
        for d in range(3):
            v = pts[p, d]
            if periodic and d != 1:
                length = px if d == 0 else pz
                v = v - length * math.floor(v / length)
                c = int(v / length * nc[d])
            else:
                c = int((v - lo[d]) / ext[d] * nc[d]) if ext[d] > 0 else 0
            ci[p, d] = min(max(c, 0), nc[d] - 1)
        cell[p] = (ci[p, 0] * nc[1] + ci[p, 1]) * nc[2] + ci[p, 2]
    start = np.empty(nc[0] * nc[1] * nc[2] + 1, dtype=np.int64)
    order = np.empty(n, dtype=np.int64)
    bucket_order(cell, start, order)
    d02 = d0 * d0
    found = []
    for p in range(n):
        for ox in range(-1, 2) if nc[0] > 1 else range(1):
            jx = _neighbour_cell(ci[p, 0], ox, nc[0], periodic)
            if jx < 0:
                continue
            for oy in range(-1, 2) if nc[1] > 1 else range(1):
                jy = _neighbour_cell(ci[p, 1], oy, nc[1], False)
                if jy < 0:
                    continue
                for oz in range(-1, 2) if nc[2] > 1 else range(1):
                    jz = _neighbour_cell(ci[p, 2], oz, nc[2], periodic)
                    if jz < 0:
                        continue
                    c = (jx * nc[1] + jy) * nc[2] + jz
                    for k in range(start[c], start[c + 1]):
                        q = order[k]
                        if q <= p or owner[q] == owner[p]:
                            continue
                        rx = pts[p, 0] - pts[q, 0]
                        ry = pts[p, 1] - pts[q, 1]
                        rz = pts[p, 2] - pts[q, 2]
                        if periodic:
                            rx -= px * math.floor(rx / px + 0.5)
                            rz -= pz * math.floor(rz / pz + 0.5)
                        if rx * rx + ry * ry + rz * rz < d02:
                            found.append((p, q))
    out = np.empty((len(found), 2), dtype=np.int64)
    for k in range(len(found)):
        out[k, 0] = found[k][0]
        out[k, 1] = found[k][1]
    return out


# ------------------------------------------------------------------------ mesh
@jit
def surface_measures(x, faces, vgrad, nodal_area, normal, moment):
    """One pass over the faces of a closed surface (references: ``bie.mesh``).

    Per face (a, b, c): area vector A_f = ½ (b − a) × (c − a), V_f = a · (b × c)/6
    (the tetrahedron with the origin).  Fills ∂V/∂x (``vgrad``: (b × c)/6 to a, cyclic),
    the barycentric nodal areas (|A_f|/3 to each vertex), the unit area-weighted node
    normals and the first moment Σ_f V_f (a + b + c)/4 (``moment``, (3,)).  Returns
    (volume, area, min quality 4√3|A_f|/Σ l², min_f A_f · (n_a + n_b + n_c)): the last is
    ≤ 0 for a folded (inverted) element.
    """
    n = x.shape[0]
    for i in range(n):
        nodal_area[i] = 0.0
        for d in range(3):
            vgrad[i, d] = 0.0
            normal[i, d] = 0.0
    for d in range(3):
        moment[d] = 0.0
    vol = 0.0
    area = 0.0
    qmin = np.inf
    c6 = 1.0 / 6.0
    q0 = 4.0 * math.sqrt(3.0)
    for e in range(faces.shape[0]):
        i0 = faces[e, 0]
        i1 = faces[e, 1]
        i2 = faces[e, 2]
        ax, ay, az = x[i0, 0], x[i0, 1], x[i0, 2]
        bx, by, bz = x[i1, 0], x[i1, 1], x[i1, 2]
        cx, cy, cz = x[i2, 0], x[i2, 1], x[i2, 2]
        ux, uy, uz = bx - ax, by - ay, bz - az
        wx, wy, wz = cx - ax, cy - ay, cz - az
        nx = 0.5 * (uy * wz - uz * wy)
        ny = 0.5 * (uz * wx - ux * wz)
        nz = 0.5 * (ux * wy - uy * wx)
        ar = math.sqrt(nx * nx + ny * ny + nz * nz)
        area += ar
        l2 = (ux * ux + uy * uy + uz * uz + wx * wx + wy * wy + wz * wz
              + (cx - bx) ** 2 + (cy - by) ** 2 + (cz - bz) ** 2)
        qmin = min(qmin, q0 * ar / l2)
        # b × c, c × a, a × b
        p0x, p0y, p0z = by * cz - bz * cy, bz * cx - bx * cz, bx * cy - by * cx
        p1x, p1y, p1z = cy * az - cz * ay, cz * ax - cx * az, cx * ay - cy * ax
        p2x, p2y, p2z = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
        vt = (ax * p0x + ay * p0y + az * p0z) * c6
        vol += vt
        moment[0] += vt * (ax + bx + cx) * 0.25
        moment[1] += vt * (ay + by + cy) * 0.25
        moment[2] += vt * (az + bz + cz) * 0.25
        vgrad[i0, 0] += p0x * c6
        vgrad[i0, 1] += p0y * c6
        vgrad[i0, 2] += p0z * c6
        vgrad[i1, 0] += p1x * c6
        vgrad[i1, 1] += p1y * c6
        vgrad[i1, 2] += p1z * c6
        vgrad[i2, 0] += p2x * c6
        vgrad[i2, 1] += p2y * c6
        vgrad[i2, 2] += p2z * c6
        for i in (i0, i1, i2):
            nodal_area[i] += ar / 3.0
            normal[i, 0] += nx
            normal[i, 1] += ny
            normal[i, 2] += nz
    for i in range(n):
        r = math.sqrt(normal[i, 0] ** 2 + normal[i, 1] ** 2 + normal[i, 2] ** 2)
        for d in range(3):
            normal[i, d] /= r
    fold = np.inf
    for e in range(faces.shape[0]):
        i0 = faces[e, 0]
        i1 = faces[e, 1]
        i2 = faces[e, 2]
        ux, uy, uz = x[i1, 0] - x[i0, 0], x[i1, 1] - x[i0, 1], x[i1, 2] - x[i0, 2]
        wx, wy, wz = x[i2, 0] - x[i0, 0], x[i2, 1] - x[i0, 1], x[i2, 2] - x[i0, 2]
        s = 0.0
        for d, nd in ((0, 0.5 * (uy * wz - uz * wy)), (1, 0.5 * (uz * wx - ux * wz)),
                      (2, 0.5 * (ux * wy - uy * wx))):
            s += nd * (normal[i0, d] + normal[i1, d] + normal[i2, d])
        fold = min(fold, s)
    return vol, area, qmin, fold
