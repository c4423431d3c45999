"""Spectral Stokes solver for a smooth force density in the periodic slit.

Problem
-------
In the slit 0 ≤ y ≤ H, periodic in x (period Lx) and z (period Lz), viscosity
μ = 1::

    −∇p + ∇²u = −f,     ∇·u = 0,
    u(x, 0, z) = u_bot(x, z),     u(x, H, z) = u_top(x, z).

This is the smooth *global* problem of the general geometry Ewald-like method
(GGEM; Hernández-Ortiz, de Pablo & Graham, PRL 98, 140602, 2007): the caller
spreads Gaussian-regularised point forces onto the grid and prescribes the wall
velocities that cancel the local (free-space) part on the walls; this module
only solves the PDE on the grid.

Discretisation
--------------
Fourier in x and z (uniform points x_i = i Lx/nx, z_l = l Lz/nz; real FFTs,
``scipy.fft.rfft2``), Chebyshev–Gauss–Lobatto collocation in y,
y_j = H(1 − cos(πj/ny))/2, j = 0..ny (Canuto, Hussaini, Quarteroni & Zang,
*Spectral Methods*, Springer 2006/2007).
For a wavevector k = (kx, kz) ≠ 0, k = |k|, D = d/dy, the in-plane velocity
is written as a = k̂·(u, w) (along k̂) and b = −k̂z u + k̂x w (perpendicular),
likewise f_a, f_b, and the Fourier-transformed equations are::

    (D² − k²) a = i k p − f_a,      (D² − k²) v = D p − f_y,
    (D² − k²) b = −f_b,             i k a + D v = 0.

Wall-normal velocity and influence matrix
-----------------------------------------
Eliminating p and a gives the clamped fourth-order problem
(D² − k²)² v = i k D f_a + k² f_y with v and D v = −i k a prescribed on both
walls.  It is split into two Dirichlet Helmholtz problems (Kim, Moin & Moser,
J. Fluid Mech. 177, 133, 1987)::

    (D² − k²) φ = i k D f_a + k² f_y,        (D² − k²) v = φ,

where φ = D p − f_y (the wall-normal pressure gradient, less the force) has
unknown wall values.  These are found by the influence-matrix method of
Kleiser & Schumann (1980): φ = φ0 + c1 φ1 + c2 φ2, v = v0 + c1 v1 + c2 v2,
where (φ0, v0) carry the force and the Dirichlet wall values of v with φ0 = 0
on the walls, and (φ_m, v_m) are the discrete responses to φ = 1 on wall m
with v = 0 on both walls.  The constants follow from the two Neumann
conditions D v = −i k a_wall through the 2×2 influence matrix
Z(k) = [[D v1, D v2] at y = 0; [D v1, D v2] at y = H], built from the
*discrete* responses and inverted once per mode in the constructor, so the
discrete clamped collocation problem is solved exactly.  Then a = i D v / k,
b from its own Helmholtz problem, and (on request) p = D φ / k² − i f_a / k
(from the a-momentum; then D p − f_y = φ at the interior nodes, and it takes
one derivative of φ instead of three of v, which keeps the rounding error of p
near that of u).

This is the Kleiser–Schumann idea applied to v instead of to p (the suggested
primitive-variable form: pressure Poisson equation plus zero divergence at the
walls).  It was chosen because it is at least as exact and cheaper: continuity
i k a + D v = 0 holds *identically* at every collocation node (a is defined
from v), while the primitive-variable collocation form without a tau
correction leaves an interior divergence of the size of the truncation error;
and it needs three Helmholtz solves per mode (φ, v, b) instead of four
(p, a, v, b).  The discrete velocity solves the collocation form of the v–φ
system exactly, with the wall conditions exact; the residual of the
primitive-variable momentum equations at the nodes is of the size of the
truncation error, i.e. spectrally small, as it is for the primitive form.

Mean flow (k = 0): D² u0 = −f_x0 and D² w0 = −f_z0 with the wall values;
v0 is uniform and equal to the plane-mean wall-normal wall velocity, which must
be the same on both walls (mass conservation: otherwise ValueError);
D p0 = f_y0, gauged to zero volume mean.

Helmholtz solves by matrix diagonalisation
------------------------------------------
Every Dirichlet problem (D² − k²) u = r, u(0) = g0, u(H) = gH is solved for
all modes at once (Haidvogel & Zang, J. Comput. Phys. 30, 167, 1979): with the
interior block D2_II = V Λ V⁻¹ of the collocation second-derivative matrix,
u_I = V (Λ − k²)⁻¹ V⁻¹ (r_I − D2_I0 g0 − D2_IN gH).  Each solve is a pair of
real (ny−1)-square matrix products on a block of all modes (BLAS), no
factorisation per mode.  The products with V⁻¹ are merged with the
derivative matrices (V⁻¹ D, D V) and with the wall columns (V⁻¹ D2_I0,
V⁻¹ D2_IN), and the v-problem starts from the eigen-coordinates of φ (both
share V), so a solve costs five real products in y (V⁻¹·[D f_a; f_y],
V⁻¹·f_b, V·v̂, (D V)·v̂, V·b̂) plus two real FFTs and three fused
element-wise passes (numba) over the spectral arrays.  The influence matrices
Z(k), the shifts (Λ − k²)⁻¹ and all these matrices are built once per grid.

Nyquist modes
-------------
For even nx (nz) the kx = ±π nx/Lx (kz = π nz/Lz) modes are zeroed in the
force and in the wall data, hence in the solution: a grid mode e^{i N x} is
its own alias of e^{−i N x}, whose rotation k̂ and odd terms i k differ, so
no real-field-consistent choice exists.  For well-resolved smooth data the
Nyquist content is negligible; the wall rows of the solution reproduce the
wall data without it.

References
----------
* Canuto, Hussaini, Quarteroni & Zang, *Spectral Methods: Fundamentals in
  Single Domains* (2006) and *Evolution to Complex Geometries and Applications
  to Fluid Dynamics* (2007), Springer.
* Haidvogel & Zang, "The accurate solution of Poisson's equation by expansion
  in Chebyshev polynomials", J. Comput. Phys. 30, 167 (1979).
* Hernández-Ortiz, de Pablo & Graham, "Fast computation of many-particle
  hydrodynamic and electrostatic interactions in a confined geometry",
  Phys. Rev. Lett. 98, 140602 (2007).
* Kim, Moin & Moser, "Turbulence statistics in fully developed channel flow at
  low Reynolds number", J. Fluid Mech. 177, 133 (1987).
* Kleiser & Schumann, "Treatment of incompressibility and boundary conditions
  in 3-D numerical spectral simulations of plane channel flows", Proc. 3rd
  GAMM Conf. Numerical Methods in Fluid Mechanics, Vieweg, 165 (1980).
* Trefethen, *Spectral Methods in MATLAB*, SIAM (2000).
"""
from __future__ import annotations

import numbers

import numba
import numpy as np
import scipy.fft
from margio.threads import one_blas_thread

from .chebyshev import check_length, clenshaw_curtis_weights, lobatto_diff, lobatto_points

__all__ = ["SlitStokes"]


def _rmatmul(a: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Real matrix a (m, n) times C-contiguous complex x (n, M): one real GEMM."""
    return (a @ x.view(np.float64)).view(np.complex128)


# One fused pass over the spectral arrays per stage (numba; the matrix products
# in y stay with BLAS).  Arrays are laid out y first: (ny+1, [component,] mode).
_jit = numba.njit(cache=True, fastmath=False, error_model="numpy")


@_jit
def _pack(fh, ub, ut, kxm, kzm, k2m, cx, cz, q, b):
    """Right-hand sides in y of the φ and b problems, per mode.

    q[:n1] = i (kx f_x + kz f_z) = i k f_a,  q[n1:] = k² f_y;
    b = −f_b = cz f_x − cx f_z at the interior rows, the wall values of b on rows
    0 and n1 − 1 (so that one product with [−V⁻¹D2_I0 | V⁻¹ | −V⁻¹D2_IN] gives
    V⁻¹ times the Helmholtz right-hand side including the wall terms).
    """
    n1, _, m = fh.shape
    for j in range(n1):
        for i in range(m):
            fx = fh[j, 0, i]
            fz = fh[j, 2, i]
            q[j, i] = 1j * (kxm[i] * fx + kzm[i] * fz)
            q[n1 + j, i] = k2m[i] * fh[j, 1, i]
            b[j, i] = cz[i] * fx - cx[i] * fz
    for i in range(m):
        b[0, i] = cx[i] * ub[2, i] - cz[i] * ub[0, i]
        b[n1 - 1, i] = cx[i] * ut[2, i] - cz[i] * ut[0, i]


@_jit
def _eigen_stage(p, bh, shift, e0, en, dvw, ub, ut, kxm, kzm, zinv, vhat, c):
    """Divide by (Λ − k²) in eigen-coordinates and apply the influence matrix.

    In place: p ← φ̂0 = S p and bh ← b̂ = S bh, with S = (Λ − k²)⁻¹.  Fills
    vhat (n1, m): wall rows v_bot, v_top, interior rows the eigen-coordinates
    v̂ = v̂0 + c1 v̂1 + c2 v̂2 with v̂0 = S (φ̂0 − e0 v_bot − en v_top) and
    v̂_m = −S² e_m (responses to φ = 1 on wall m); c (2, m) gets c1, c2 from
    D v = −i k a at both walls, D v at the walls being dvw @ vhat.
    """
    ni, m = p.shape
    acc0 = np.empty(m, dtype=np.complex128)
    acc1 = np.empty(m, dtype=np.complex128)
    for i in range(m):
        vb = ub[1, i]
        vt = ut[1, i]
        vhat[0, i] = vb
        vhat[ni + 1, i] = vt
        acc0[i] = dvw[0, 0] * vb + dvw[0, ni + 1] * vt
        acc1[i] = dvw[1, 0] * vb + dvw[1, ni + 1] * vt
    for j in range(ni):
        for i in range(m):
            s = shift[j, i]
            ph = p[j, i] * s
            p[j, i] = ph
            bh[j, i] *= s
            vh = (ph - e0[j] * ub[1, i] - en[j] * ut[1, i]) * s
            vhat[j + 1, i] = vh
            acc0[i] += dvw[0, j + 1] * vh
            acc1[i] += dvw[1, j + 1] * vh
    for i in range(m):
        r0 = -1j * (kxm[i] * ub[0, i] + kzm[i] * ub[2, i]) - acc0[i]
        r1 = -1j * (kxm[i] * ut[0, i] + kzm[i] * ut[2, i]) - acc1[i]
        c[0, i] = zinv[0, 0, i] * r0 + zinv[0, 1, i] * r1
        c[1, i] = zinv[1, 0, i] * r0 + zinv[1, 1, i] * r1
    for j in range(ni):
        for i in range(m):
            s = shift[j, i]
            vhat[j + 1, i] -= s * s * (c[0, i] * e0[j] + c[1, i] * en[j])


@_jit
def _assemble(dv, vi, bi, ub, ut, ax, az, cx, cz, out):
    """Velocity modes out (n1, 3, m) from D v, v and b (interior rows).

    a = i D v / k, u = cx a − cz b, w = cz a + cx b (with ax = kx/k², az = kz/k²);
    the wall rows are the (Nyquist-free) wall data themselves.
    """
    n1, m = dv.shape
    for i in range(m):
        for comp in range(3):
            out[0, comp, i] = ub[comp, i]
            out[n1 - 1, comp, i] = ut[comp, i]
    for j in range(1, n1 - 1):
        for i in range(m):
            d = dv[j, i]
            b = bi[j - 1, i]
            out[j, 0, i] = 1j * ax[i] * d - cz[i] * b
            out[j, 1, i] = vi[j - 1, i]
            out[j, 2, i] = 1j * az[i] * d + cx[i] * b


class SlitStokes:
    """Fourier–Chebyshev Stokes solver in the periodic slit (see the module docstring).

    Everything that depends only on the grid (Chebyshev matrices, the
    eigen-decomposition of the Dirichlet second-derivative block, the shifts
    1/(λ − k²) of every mode, the influence matrices of every mode, inverted)
    is computed here, once; :meth:`solve` is then two real FFTs, five real
    matrix products in y over all modes at once and three fused passes.

    Parameters
    ----------
    lx, lz : float
        Periods in x and z.
    h : float
        Slit width H (walls at y = 0 and y = H).
    nx, nz : int
        Uniform grid points in x and z (≥ 4).
    ny : int
        Chebyshev degree in y (≥ 8); ny + 1 points.
    workers : int, optional
        Threads for ``scipy.fft``.  The matrix products run on one BLAS thread
        (:func:`margio.threads.one_blas_thread`, see :meth:`solve`).

    Attributes
    ----------
    x, y, z : numpy.ndarray
        Grid coordinates (nx,), (ny+1,) ascending from 0 to H, (nz,).
    shape : tuple
        (3, nx, ny+1, nz), the layout of vector fields (component first).
    wall_shape : tuple
        (3, nx, nz), the layout of wall velocities.
    kx, kz : numpy.ndarray
        Wavenumbers of the full x transform (nx,) and of the real z transform
        (nz//2 + 1,).
    D : numpy.ndarray
        (ny+1, ny+1) Chebyshev first-derivative matrix in y.
    """

    def __init__(self, lx, lz, h, nx, nz, ny, workers=1):
        self.lx = check_length("lx", lx)
        self.lz = check_length("lz", lz)
        self.h = check_length("h", h)
        for name, value, least in (("nx", nx, 4), ("nz", nz, 4), ("ny", ny, 8),
                                   ("workers", workers, 1)):
            if (not isinstance(value, numbers.Integral) or isinstance(value, bool)
                    or value < least):
                raise ValueError(f"{name} must be an integer >= {least}, got {value!r}")
        self.nx, self.nz, self.ny, self.workers = int(nx), int(nz), int(ny), int(workers)
        nx, nz, ny = self.nx, self.nz, self.ny

        self.x = self.lx * np.arange(nx) / nx
        self.z = self.lz * np.arange(nz) / nz
        self.y = lobatto_points(ny, self.h)
        self.shape = (3, nx, ny + 1, nz)
        self.wall_shape = (3, nx, nz)
        self._nzr = nz // 2 + 1
        self._m = nx * self._nzr

        # --- Chebyshev matrices and the diagonalised Dirichlet block D2_II = V Λ V⁻¹
        d = lobatto_diff(ny, self.h)
        d2 = d @ d
        self.D = d
        lam, vec = np.linalg.eig(d2[1:-1, 1:-1])
        if np.abs(lam.imag).max() > 1e-8 * np.abs(lam.real).max() or lam.real.max() >= 0:
            raise RuntimeError("Chebyshev Dirichlet D2 block is not negative real-diagonalisable")
        order = np.argsort(-lam.real)
        lam, vec = lam.real[order], np.ascontiguousarray(vec.real[:, order])
        vinv = np.linalg.inv(vec)
        e0, en = vinv @ d2[1:-1, 0], vinv @ d2[1:-1, -1]
        zero = np.zeros((ny - 1, 1))
        self._v = vec                                               # V   (ny-1, ny-1)
        self._e0, self._en = e0, en                                 # V⁻¹ D2_I0, V⁻¹ D2_IN
        # [V⁻¹ D_I· | V⁻¹ padded]: one product gives V⁻¹ (D f_a-part, f_y-part)
        self._e_phi = np.hstack([vinv @ d[1:-1, :], zero, vinv, zero])
        # [−e0 | V⁻¹ | −en]: V⁻¹ (r_I − D2_I0 g0 − D2_IN gH) from [g0; r_I; gH]
        self._e_bc = np.hstack([-e0[:, None], vinv, -en[:, None]])
        # D from [g0; eigen-coordinates; gH]: D v = D_·I V v̂ + D_·0 g0 + D_·N gH
        self._d_eig = np.hstack([d[:, :1], d[:, 1:-1] @ vec, d[:, -1:]])
        self._d_eig_w = np.ascontiguousarray(self._d_eig[[0, -1]])
        self._cc = clenshaw_curtis_weights(ny, self.h)

        # --- wavenumbers of the (nx, nz//2+1) modes, flattened in C order
        self.kx = 2.0 * np.pi * np.fft.fftfreq(nx, d=self.lx / nx)
        self.kz = 2.0 * np.pi * np.fft.rfftfreq(nz, d=self.lz / nz)
        kxg, kzg = np.meshgrid(self.kx, self.kz, indexing="ij")
        nyq = np.zeros((nx, self._nzr), dtype=bool)
        if nx % 2 == 0:
            nyq[nx // 2, :] = True
        if nz % 2 == 0:
            nyq[:, -1] = True
        kxg, kzg, nyq = kxg.ravel(), kzg.ravel(), nyq.ravel()
        k2 = kxg ** 2 + kzg ** 2
        live = (k2 > 0) & ~nyq                # modes of the influence-matrix path
        kk = np.sqrt(np.where(k2 > 0, k2, 1.0))
        self._nyq = nyq
        self._shift = 1.0 / (lam[:, None] - k2[None, :])           # (ny-1, M), all < 0
        # per-mode coefficients, zero on the Nyquist modes (so they stay zero)
        keep = ~nyq
        self._kxm = np.where(keep, kxg, 0.0)
        self._kzm = np.where(keep, kzg, 0.0)
        self._k2m = np.where(keep, k2, 0.0)
        self._cx = np.where(keep, np.where(k2 > 0, kxg / kk, 1.0), 0.0)  # k = 0: a = x, b = z
        self._cz = np.where(keep, np.where(k2 > 0, kzg / kk, 0.0), 0.0)
        self._invk2 = np.where(live, 1.0 / kk ** 2, 0.0)
        self._ax = self._kxm * self._invk2
        self._az = self._kzm * self._invk2

        # --- influence matrices from the discrete responses v̂_m = −S² e_m
        s2 = self._shift ** 2
        dvw1 = -self._d_eig_w[:, 1:-1] @ (s2 * e0[:, None])        # (2, M): D v1 at walls
        dvw2 = -self._d_eig_w[:, 1:-1] @ (s2 * en[:, None])
        z00, z10, z01, z11 = dvw1[0], dvw1[1], dvw2[0], dvw2[1]
        det = z00 * z11 - z01 * z10
        if np.any(np.abs(det[live]) <= 1e-14 * np.abs(z00 * z11)[live]):
            raise RuntimeError("singular influence matrix")
        det = np.where(live, det, 1.0)
        zinv = np.array([[z11, -z01], [-z10, z00]]) / det
        zinv[:, :, ~live] = 0.0
        self._zinv = np.ascontiguousarray(zinv)                     # (2, 2, M)

    # ------------------------------------------------------------------ helpers
    def _check_array(self, name: str, a, shape) -> np.ndarray:
        if np.iscomplexobj(a):
            raise ValueError(f"{name} must be real")
        try:
            a = np.asarray(a, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a real numeric array") from None
        if a.shape != shape:
            raise ValueError(f"{name} must have shape {shape}, got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name} contains non-finite values")
        return a

    def _wall_hat(self, u) -> np.ndarray:
        """(3, M) complex transform of a wall field (zeros for None), Nyquist zeroed."""
        if u is None:
            return np.zeros((3, self._m), dtype=complex)
        uh = scipy.fft.rfft2(u, axes=(1, 2), workers=self.workers).reshape(3, self._m)
        uh[:, self._nyq] = 0.0
        return uh

    def _spectral(self, f, u_bot, u_top, want_p):
        """Velocity modes (ny+1, 3, M) and, if want_p, pressure modes (ny+1, M)."""
        f = self._check_array("f", f, self.shape)
        if u_bot is not None:
            u_bot = self._check_array("u_bot", u_bot, self.wall_shape)
        if u_top is not None:
            u_top = self._check_array("u_top", u_top, self.wall_shape)
        n1, m = self.ny + 1, self._m

        # plane-mean wall-normal velocity: mass conservation
        vb = 0.0 if u_bot is None else float(u_bot[1].mean())
        vt = 0.0 if u_top is None else float(u_top[1].mean())
        scale = max(0.0 if u_bot is None else np.abs(u_bot).max(),
                    0.0 if u_top is None else np.abs(u_top).max())
        if abs(vb - vt) > 1e-12 * scale:
            raise ValueError(f"plane-mean wall-normal wall velocity differs between the walls "
                             f"({vb:.6g} at y=0, {vt:.6g} at y=H): violates mass conservation")

        # forward transforms, y first: (ny+1, 3, M)
        fh = scipy.fft.rfft2(f.transpose(2, 0, 1, 3), axes=(2, 3), workers=self.workers)
        fh = fh.reshape(n1, 3, m)
        ub, ut = self._wall_hat(u_bot), self._wall_hat(u_top)

        q = np.empty((2 * n1, m), dtype=complex)
        b = np.empty((n1, m), dtype=complex)
        _pack(fh, ub, ut, self._kxm, self._kzm, self._k2m, self._cx, self._cz, q, b)
        phat = _rmatmul(self._e_phi, q)          # V⁻¹ (i k D f_a + k² f_y)_I
        bh = _rmatmul(self._e_bc, b)             # V⁻¹ (−f_b − wall terms)_I
        vhat = np.empty((n1, m), dtype=complex)
        c = np.empty((2, m), dtype=complex)
        _eigen_stage(phat, bh, self._shift, self._e0, self._en, self._d_eig_w, ub, ut,
                     self._kxm, self._kzm, self._zinv, vhat, c)
        vi = _rmatmul(self._v, vhat[1:-1])
        dv = _rmatmul(self._d_eig, vhat)
        bi = _rmatmul(self._v, bh)
        uh = np.empty((n1, 3, m), dtype=complex)
        _assemble(dv, vi, bi, ub, ut, self._ax, self._az, self._cx, self._cz, uh)

        # k = 0: D² u0 = −f_x0 with the wall values, v0 uniform
        col = np.concatenate([ub[:1, 0], -fh[1:-1, 0, 0], ut[:1, 0]])
        uh[1:-1, 0, 0] = self._v @ (self._shift[:, 0] * (self._e_bc @ col))
        uh[:, 1, 0] = 0.5 * (vb + vt) * self.nx * self.nz      # unnormalised FFT mean

        ph = None
        if want_p:
            # φ = φ0 + c1 φ1 + c2 φ2 (eigen-coordinates φ̂_m = −S e_m), then
            # p = (D φ − i k f_a) / k², i.e. D φ / k² − i f_a / k
            phi = np.empty((n1, m), dtype=complex)
            phi[0], phi[-1] = c[0], c[1]
            phi[1:-1] = phat - self._shift * (self._e0[:, None] * c[0] + self._en[:, None] * c[1])
            ph = (_rmatmul(self._d_eig, phi) - q[:n1]) * self._invk2
            # k = 0: D p0 = f_y0 with p0(0) = 0, then zero volume mean
            p0 = np.zeros(n1, dtype=complex)
            p0[1:] = np.linalg.solve(self.D[1:, 1:], fh[1:, 1, 0])
            ph[:, 0] = p0 - (self._cc @ p0) / self.h
        return uh, ph

    def _to_real(self, g: np.ndarray, refine=None) -> np.ndarray:
        """Inverse real FFT of modes (ny+1, C, M) to a field (C, nx, ny+1, nz).

        ``refine = (fx, fz)``: the same band-limited field on a finer fx × fz grid
        (zero-padded modes; exact, the Nyquist modes being zero).
        """
        g = g.reshape(self.ny + 1, -1, self.nx, self._nzr).transpose(1, 2, 0, 3)
        if refine is None or tuple(refine) == (self.nx, self.nz):
            return scipy.fft.irfft2(g, s=(self.nx, self.nz), axes=(1, 3), workers=self.workers)
        fx, fz = (int(n) for n in refine)
        if fx < self.nx or fz < self.nz:
            raise ValueError(f"refine {refine} is coarser than the grid ({self.nx}, {self.nz})")
        hx, hz = self.nx // 2, self.nz // 2
        pad = np.zeros(g.shape[:1] + (fx, g.shape[2], fz // 2 + 1), dtype=complex)
        pad[:, :hx, :, :hz] = g[:, :hx, :, :hz]
        pad[:, fx - (self.nx - hx - 1):, :, :hz] = g[:, hx + 1:, :, :hz]
        return scipy.fft.irfft2(pad, s=(fx, fz), axes=(1, 3), workers=self.workers) * (
            fx * fz / (self.nx * self.nz))

    # ------------------------------------------------------------------ public
    def solve(self, f, u_bot=None, u_top=None, *, return_pressure=False, refine=None):
        """Velocity of Stokes flow driven by the force density f and the walls.

        Parameters
        ----------
        f : array_like
            (3, nx, ny+1, nz) real force density on the grid (component first).
        u_bot, u_top : array_like or None, optional
            (3, nx, nz) wall velocities at y = 0 and y = H; None = at rest.
            Their plane-mean y-velocities must agree (mass conservation).
        return_pressure : bool, optional
            Also return the pressure (zero volume mean).
        refine : (fx, fz), optional
            Return u on a finer fx × fz grid in x and z (its Fourier series
            zero-padded: the same band-limited field, for a cheaper, more
            accurate interpolation), without a second transform.

        Returns
        -------
        numpy.ndarray or tuple
            u, shape (3, nx, ny+1, nz) (or (3, fx, ny+1, fz)); or (u, p) with p
            of shape (nx, ny+1, nz).

        Raises
        ------
        ValueError
            Wrong shape, non-finite or complex input, or unequal mean
            wall-normal wall velocities.
        """
        # one BLAS thread, as hmc.master's dense solves: the products gain nothing from a
        # second one, and a multithreaded OpenBLAS keeps its workers spinning after each call,
        # which took the second core from the numba kernels that follow (24 capsules, nsub 2,
        # φ_v 0.12: one scene evaluation on 2 threads 258 → ~210 ms)
        with one_blas_thread():
            uh, ph = self._spectral(f, u_bot, u_top, return_pressure)
            u = self._to_real(uh, refine)
        if not return_pressure:
            return u
        return u, self._to_real(ph[:, None, :])[0]

    def pressure(self, f, u_bot=None, u_top=None) -> np.ndarray:
        """Pressure (nx, ny+1, nz), zero volume mean, for the same data as :meth:`solve`."""
        return self.solve(f, u_bot, u_top, return_pressure=True)[1]
