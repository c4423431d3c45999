"""The Green's function of the periodic slit by GGEM (Hernández-Ortiz, de Pablo & Graham 2007).

Geometry: no-slip walls y = 0 and y = H, periodic in x (period Lx) and z
(period Lz).  G_slit(x, x_s)·F/(8πμ) is the velocity at x due to a point force
F at x_s and all its periodic images, vanishing on both walls.  (The walls'
own motion, the background shear, is the flow object's, as for Blake.)

Splitting (General geometry Ewald-like method, GGEM: Hernández-Ortiz, de Pablo
& Graham, PRL 98, 140602, 2007; for boundary integrals Kumar & Graham,
J. Comput. Phys. 231, 6682, 2012).  Each point force F δ(x − x_s) is written
as F [δ − g] + F g with the *modified* Gaussian

    g(r) = α³ π^{−3/2} e^{−α²r²} (5/2 − α²r²)

(zero second moment: the flow of δ − g then decays like e^{−α²r²}; with the
plain Gaussian it would keep a 1/r³ potential-dipole tail and could not be
cut off).

* local part: the free-space flow of δ − g,
  S_l(r) = (δ/r + r r/r³) erfc(αr) − (2α/√π)(δ − r r/r²) e^{−α²r²},
  summed over the minimum images within the cutoff r_c (cell lists; its radial
  factors from a cubic Hermite table, :func:`screened_table`);
* global part: the slit flow of the smooth density Σ_s F_s g(x − x_s) with
  the wall values u = −u_local on y = 0 and y = H, solved on a grid (Fourier
  in x and z, Chebyshev in y: :class:`bie.slit.grid_stokes.SlitStokes`), the
  density spread exactly at the grid points, the velocity interpolated back
  (Lagrange of ``order`` points in x and z, barycentric Chebyshev in y).

Their sum solves Stokes with the point forces in the slit and vanishes on the
walls.  S − S_l = S_g (the free-space flow of g) is regular:
S_g(0) = (4α/√π) δ, so at a source point the regular part of G_slit is
(G_slit − S)(x_s, x_s) = −S_g(0) + u_global(x_s).

Settings from a tolerance ``tol`` (relative velocity error aimed at; the
accuracy-against-cost benchmark measures what each gives): β = √ln(1/tol),
cutoff r_c = (β + 0.5)/α, spreading ball (β + 0.8)/α, grid spacing in x and
z ≤ π/k_max and Chebyshev degree ≥ k_max H/2 with k_max the wavenumber at
which the spectrum of g, e^{−k²/4α²}(1 + k²/4α²), falls to tol.

Near walls the wall data −u_local vary on the scale of a source's distance to
the wall; a source closer to a wall than about the grid spacing is not
resolved (the error is measured in the tests and benchmarks).
"""
from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from .. import _kernels as K
from ..errors import GeometryError
from ..greens import Green
from . import _kernels as KS
from .chebyshev import lobatto_weights
from .grid_stokes import SlitStokes


def _kmax(alpha: float, tol: float) -> float:
    """Wavenumber where the modified-Gaussian spectrum e^{−q}(1 + q), q = k²/4α², falls to tol."""
    q = max(1.0, math.log(1.0 / tol))
    for _ in range(60):                        # Newton on q − ln(1 + q) = ln(1/tol)
        q -= (q - math.log1p(q) - math.log(1.0 / tol)) / (1.0 - 1.0 / (1.0 + q))
    return 2.0 * alpha * math.sqrt(q)


def fft_size(n: float) -> int:
    """The smallest even FFT-friendly (5-smooth) length ≥ n: a length with a large prime
    factor costs the FFTs up to twice as much (measured: 74 points 23 ms, 80 points 15 ms).
    Used for the gather grid, whose size costs only its transform; the solve grid keeps
    the smallest even size, as the spreading cost grows with it."""
    from scipy import fft

    m = fft.next_fast_len(max(2, math.ceil(n)), real=True)
    while m % 2:
        m = fft.next_fast_len(m + 1, real=True)
    return m


def screened_table(alpha: float, cutoff: float, intervals: int = 4096):
    """Cubic Hermite table of the screened Stokeslet's radial factors on [0, cutoff].

    S_l(r)·f = (P(r)/r) f + (Q(r)/r³)(r·f) r with P = erfc(αr) − r g(r) and
    Q = erfc(αr) + r g(r), g = (2α/√π) e^{−α²r²}; both are smooth with P(0) = Q(0) = 1,
    P' = 2g(α²r² − 1), Q' = −2α²r² g.  Returns (table, 1/h): rows P, hP', Q, hQ' at
    r = i h, h = cutoff/intervals (two rows past the cutoff for the last interval).
    The Hermite error, h⁴/384·max|f⁗|, is ~1e-15 at the default 4096 intervals.
    """
    from scipy.special import erfc

    h = cutoff / intervals
    r = np.arange(intervals + 2) * h
    g = 2.0 * alpha / math.sqrt(math.pi) * np.exp(-(alpha * r) ** 2)
    e = erfc(alpha * r)
    tab = np.column_stack([e - r * g, h * 2.0 * g * (alpha * alpha * r * r - 1.0),
                           e + r * g, h * (-2.0 * alpha * alpha * r * r * g)])
    return np.ascontiguousarray(tab), 1.0 / h


def screening_width(tol: float, image: bool = False) -> float:
    """αr_c for a tolerance: √ln(1/tol) + 0.5 (the cutoff and the spreading window),
    + 1.5 for the screened wall images, whose doublet and dipole terms carry powers of
    αR (measured: with +0.5 the images' truncation leaves 6e-3 of the wall data beyond
    the grid's Nyquist wavenumber, with +2 about 1e-7).  Their smoothed densities are
    spread over a window of (√ln(1/tol) + 1)/α."""
    return math.sqrt(math.log(1.0 / tol)) + (1.5 if image else 0.5)


#: sources within the local cutoff that :meth:`SlitSettings.for_tolerance` aims at when it
#: knows the source density: the count at the measured optimum, r_c = 2a for 24 capsules of
#: nsub 2 at φ_v 0.12 (4.64 nodes per a³ × 4π/3 × 2³)
NEIGHBOURS = 155.0


@dataclasses.dataclass(frozen=True)
class SlitSettings:
    """Numerical settings of the GGEM slit kernel (see the module docstring)."""

    alpha: float
    cutoff: float
    support: float
    nx: int
    ny: int
    nz: int
    order: int = 8
    images: bool = True
    image_cutoff: float = 0.0
    image_support: float = 0.0
    upsample: float = 1.0

    @classmethod
    def for_tolerance(cls, lx: float, h: float, lz: float, tol: float = 1e-4,
                      alpha: float | None = None, order: int | None = None,
                      density: float | None = None) -> "SlitSettings":
        """Settings aimed at relative error ``tol`` for the box lx × h × lz.

        α (unless given): the local cutoff r_c = β/α at a quarter of the smaller period,
        at least 1.2a and, without ``density``, at most 2a.  With ``density`` (point
        forces per unit volume, e.g. a capsule's nodes over the box volume), r_c is
        instead the radius holding :data:`NEIGHBOURS` sources on average,
        (K / (4π/3 · density))^{1/3}: the local sum costs ∝ density·r_c³ per target and
        the grid ∝ 1/r_c³ per volume.  That is what a sparse scene wants: one nsub-2
        capsule in a 2H box, r_c 5.1 (the quarter period), 20–23 ms an evaluation against
        173 ms at 2a, the error unchanged (~2e-6).  A suspension keeps the default: its
        capsules cluster and crowd the walls, whose images reach (β + 1.5)/α, so the mean
        density misjudges the local work (measured, the developed φ_v 0.04 state of 24
        capsules: r_c 2.9 283 ms, 2a 284 ms an evaluation, though 229 against 316 ms at
        a uniform start).
        The density is spread and the Stokes problem solved on an x–z grid just
        above the Nyquist spacing of the density (1.1×); the velocity is then
        refined spectrally (``upsample``: to 2× Nyquist, 3× for tol < 1e-5, rounded
        up to an FFT-friendly size, :func:`fft_size`) for the Lagrange gather of
        order 8 (10 for tol < 1e-5, 12 below 3e-7).
        Measured (24 spheres, 3888 nodal forces, tol 1e-4): the same node error
        (1.6e-5) as spreading on a 1.75× grid at about 0.6 of the time, and less
        wall slip of sources 0.3 from a wall (2.6e-4 against 9.3e-4 absolute for
        ten unit forces; at tol 1e-6 with 3×: 7.8e-9 of the velocity scale): the
        gather, not the density, needed the finer grid.
        """
        if not (0 < tol < 0.1):
            raise ValueError(f"slit tolerance must be in (0, 0.1), got {tol!r}")
        beta = screening_width(tol)
        if density is not None and not (np.isfinite(density) and density > 0):
            raise ValueError(f"slit source density must be > 0, got {density!r}")
        if alpha is None:
            # the local cutoff at about a quarter of the smaller period, not below 1.2a
            reach = (2.0 if density is None
                     else (NEIGHBOURS / (4.0 * math.pi / 3.0 * density)) ** (1.0 / 3.0))
            alpha = beta / max(1.2, min(0.25 * min(lx, lz), reach))
            # and the images' reach within half the period in a small box
            alpha = max(alpha, screening_width(tol, image=True) / (0.45 * min(lx, lz)))
        km = _kmax(alpha, tol)
        order = order or (8 if tol >= 1e-5 else 10 if tol >= 3e-7 else 12)
        dx = math.pi / km / 1.1
        nx = max(8, 2 * math.ceil(lx / dx / 2))
        nz = max(8, 2 * math.ceil(lz / dx / 2))
        # Chebyshev degree k_max H/2 (rounded up to even): measured (24 spheres, φ_v 0.12),
        # the node error stays 1.6e-5 (tol 1e-4) and 0.9e-7 (tol 1e-6) from 1.25× this
        # down to 0.9× and grows 3× and 15× at 0.8×; the wall slip does not change
        ny = max(16, 2 * math.ceil(km * h / 2 / 2))
        # spreading window: a ball (the kernel skips the cube's corners) of (√ln(1/tol) + 0.8)/α;
        # measured, a ball of the cutoff's radius loses accuracy (1e-4 instead of 1.4e-5)
        return cls(float(alpha), beta / alpha, (beta + 0.3) / alpha, nx, ny, nz, int(order), True,
                   screening_width(tol, image=True) / alpha, (beta + 0.5) / alpha,
                   (2.0 if tol >= 1e-5 else 3.0) / 1.1)


    def check_tolerance(self, lx: float, h: float, lz: float, tol: float) -> None:
        """Refuse settings too coarse for ``tol`` (one line naming the setting)."""
        need = SlitSettings.for_tolerance(lx, h, lz, tol, alpha=self.alpha)
        for name in ("nx", "ny", "nz", "order", "upsample"):
            if getattr(self, name) < getattr(need, name):
                raise ValueError(f"slit {name} = {getattr(self, name)} is too coarse for tol "
                                 f"{tol:g} at alpha {self.alpha:.3g}: need ≥ {getattr(need, name)}")
        for name in ("cutoff", "support") + (("image_cutoff", "image_support") if self.images else ()):
            if getattr(self, name) < getattr(need, name) * (1 - 1e-12):
                raise ValueError(f"slit {name} = {getattr(self, name):.3g} is too short for tol "
                                 f"{tol:g} at alpha {self.alpha:.3g}: need ≥ {getattr(need, name):.3g}")


#: what ``PeriodicSlit(global_per_step=True)`` holds over a step: the whole global part, only
#: its far part (the free-space smooth flow of each surface's own and near partners' forces
#: is summed directly at every stage), or all but each surface's own quadratures
#: (:meth:`PeriodicSlit.hold`)
HELD_PARTS = ("all", "far", "others")

#: the direct smooth sum's table of S_g's factors: r² up to (8a)², beyond every node pair of a
#: capsule and its near partners; 2¹⁶ intervals: the linear interpolation's error
#: (Δr²)²/8 · max|d²a/d(r²)²| is 7e-7 of S_g(0) at α 1.77 (measured; the slit's tolerance
#: is 1e-4)
SMOOTH_TABLE_R2, SMOOTH_TABLE_INTERVALS = 64.0, 65536

#: the parts of one scene evaluation that :attr:`PeriodicSlit.timings` accumulates
TIMING_PARTS = ("local", "spread", "wall_data", "solve", "gather", "self", "wall_images", "near")


class PeriodicSlit(Green):
    """G_slit of the box lx × h × lz (walls y = 0, h; periodic in x and z) by GGEM.

    Parameters
    ----------
    lx, h, lz : box periods and wall distance (units of a)
    tol : aimed relative velocity error; sets the defaults of ``settings``
        (1e-4 if neither is given)
    settings : explicit :class:`SlitSettings`; given with ``tol``, they are checked
        against it (a grid or cutoff too coarse is a ValueError naming it)
    workers : threads of the FFTs
    wall_gap : a surface nearer a wall than this gets that wall's image by the
        one-wall quadrature (:meth:`induced`); default: every surface, both walls
    density : point forces per unit volume the scene will have (its capsules' nodes over
        the box volume); chooses α for speed (:meth:`SlitSettings.for_tolerance`)
    """

    name = "slit"

    def __init__(self, lx: float, h: float, lz: float, tol: float | None = None,
                 settings: SlitSettings | None = None, workers: int = 1,
                 wall_gap: float = np.inf, density: float | None = None,
                 global_per_step: bool = False, held_part: str = "all"):
        for name, v in (("lx", lx), ("h", h), ("lz", lz)):
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"slit {name} must be > 0, got {v!r}")
        self.lx, self.h, self.lz = float(lx), float(h), float(lz)
        if not wall_gap >= 0:
            raise ValueError(f"slit wall_gap must be ≥ 0, got {wall_gap!r}")
        self.wall_gap = float(wall_gap)
        if settings is not None and tol is not None:
            settings.check_tolerance(lx, h, lz, tol)
        tol = 1e-4 if tol is None else tol
        s = settings or SlitSettings.for_tolerance(lx, h, lz, tol, density=density)
        if s.images and s.image_cutoff < s.cutoff:
            s = dataclasses.replace(s, image_cutoff=s.cutoff)
        if s.images and s.image_support < s.support:
            s = dataclasses.replace(s, image_support=s.support)
        reach = max(s.cutoff, s.image_cutoff if s.images else 0.0)
        if reach > 0.5 * min(self.lx, self.lz):
            raise ValueError(f"slit cutoff {reach:.3g} exceeds half the period "
                             f"(lx {self.lx:.3g}, lz {self.lz:.3g}): raise alpha or enlarge the box")
        if s.order < 2 or s.order % 2:
            raise ValueError(f"slit interpolation order must be even and ≥ 2, got {s.order}")
        self.settings = s
        self.tol = tol
        self.stokes = SlitStokes(self.lx, self.lz, self.h, s.nx, s.nz, s.ny, workers=workers)
        self._workers = workers
        if not s.upsample >= 1:
            raise ValueError(f"slit upsample must be ≥ 1, got {s.upsample!r}")
        self._fine_shape = tuple(max(n, fft_size(n * s.upsample)) for n in (s.nx, s.nz))
        self.ygrid = self.stokes.y
        self._ybw = lobatto_weights(s.ny)
        self._stokeslet_layers = {}     # the near corrections' free-space layer, per options
        #: wall seconds spent in each part of :meth:`induced`, summed over calls (a profile
        #: that costs nothing: the suspension reports its shares)
        self.timings = dict.fromkeys(TIMING_PARTS, 0.0)
        # the walls as targets: the x–z grid on y = 0 and y = h
        gx, gz = np.meshgrid(self.stokes.x, self.stokes.z, indexing="ij")
        self._wall_pts = [np.ascontiguousarray(np.stack([gx.ravel(), np.full(gx.size, y),
                                                         gz.ravel()], axis=1))
                          for y in (0.0, self.h)]
        # cells of at least rc/2 (stencil ±2): a target visits (2.5 rc)³, not (3 rc)³;
        # near a wall the stencil widens to cover the image cutoff
        size = s.cutoff / 2.0
        nc = lambda length: max(1, int(length // size))  # noqa: E731
        self._cells = (nc(self.lx), nc(self.h), nc(self.lz))
        cell = min(self.lx / self._cells[0], self.h / self._cells[1], self.lz / self._cells[2])
        self._stencil = (2, max(2, math.ceil(reach / cell)))
        self._table = screened_table(s.alpha, s.cutoff)
        #: the global part once per time step (its first evaluation), its nodal velocities
        #: reused by the later stages of the step (multirate: :meth:`induced`)
        self.hold(held_part)                        # checks it
        if not global_per_step:
            self.hold(None)
        self._smooth_table = None

    def __repr__(self):
        s = self.settings
        return (f"PeriodicSlit(lx={self.lx:g}, h={self.h:g}, lz={self.lz:g}, alpha={s.alpha:.3g}, "
                f"grid={s.nx}x{s.ny + 1}x{s.nz}, cutoff={s.cutoff:.3g})")

    # ---- geometry checks ----------------------------------------------------
    def check_inside(self, x, what: str = "point") -> None:
        """Refuse points on or beyond a wall (one line, naming the worst point)."""
        x = np.asarray(x, float)
        if not np.all(np.isfinite(x)):
            raise GeometryError(f"{what}: non-finite coordinates in the slit")
        y = x[..., 1]
        if y.size and (y.min() <= 0.0 or y.max() >= self.h):
            bad = float(y.min()) if y.min() <= 0 else float(y.max())
            raise GeometryError(f"{what} at y = {bad:.4g} is outside the slit 0 < y < {self.h:g}")

    # ---- the two parts --------------------------------------------------------
    def _cell_list(self, sources):
        ncx, ncy, ncz = self._cells
        start = np.empty(ncx * ncy * ncz + 1, dtype=np.int64)
        order = np.empty(sources.shape[0], dtype=np.int64)
        KS.cell_sort(sources, self.lx, self.lz, self.h, ncx, ncy, ncz, start, order)
        return start, order

    def local(self, targets, sources, forces, target_sources=None, cells=None,
              skip=None) -> np.ndarray:
        """Σ_s [S_l + I_l](x_t, x_s)·F_s over the minimum images within the cutoff (8πμ u).

        I_l: the screened image systems in the walls of sources near them
        (``settings.images``), which make the wall values of the local part smooth.
        ``skip`` = (owner of each point, boolean owners × owners), the targets being the
        sources: S_l (and a target's own-source limit) is left out between owners the matrix
        marks.
        """
        targets = np.ascontiguousarray(targets, dtype=float)
        ts = (np.full(targets.shape[0], -1, dtype=np.int64) if target_sources is None
              else np.ascontiguousarray(target_sources, dtype=np.int64))
        start, order = cells if cells is not None else self._cell_list(sources)
        if skip is None:
            towner = np.full(targets.shape[0], -1, dtype=np.int64)
            sowner = np.zeros(sources.shape[0], dtype=np.int64)
            matrix = np.zeros((1, 1), dtype=np.bool_)
        else:
            owner, matrix = skip
            if not (targets.shape == np.shape(sources) == (len(owner), 3)):
                raise ValueError("slit local: skip by owner needs the targets to be the sources, "
                                 "one owner each")
            towner = sowner = np.ascontiguousarray(owner, dtype=np.int64)
            matrix = np.ascontiguousarray(matrix, dtype=np.bool_)
        out = np.empty_like(targets)
        ncx, ncy, ncz = self._cells
        KS.screened_sum(targets, ts, sources, forces, start, order, ncx, ncy, ncz,
                        self.lx, self.lz, self.h, self.settings.alpha, self.settings.cutoff,
                        self.settings.images, self.settings.image_cutoff, *self._stencil,
                        *self._table, towner, sowner, matrix, out)
        return out

    def global_field(self, sources, forces, cells=None) -> np.ndarray:
        """The velocity (8πμ u) of the smooth part, walls corrected, on the gather grid.

        Shape (3, nx', ny+1, nz'): the solve grid refined ``settings.upsample``
        times in x and z (the solver zero-pads the modes: exact for its
        band-limited field), on which :meth:`gather` interpolates.
        """
        s = self.settings
        clock = time.perf_counter()
        grid = self._spread(sources, forces)
        clock = self._tick("spread", clock)
        walls = []
        for pts in self._wall_pts:
            u = -self.local(pts, sources, forces, cells=cells)
            u[:, 1] -= u[:, 1].mean()      # the exact plane mean is 0 (no net flux)
            walls.append(u.T.reshape(3, s.nx, s.nz))
        clock = self._tick("wall_data", clock)
        # 8π μ u: the grid solution of the density (with μ = 1) times 8π
        out = 8.0 * np.pi * self.stokes.solve(grid, walls[0] / (8.0 * np.pi),
                                              walls[1] / (8.0 * np.pi), refine=self._fine_shape)
        self._tick("solve", clock)
        return out

    def _tick(self, part, since):
        now = time.perf_counter()
        self.timings[part] += now - since
        return now

    def _spread(self, sources, forces) -> np.ndarray:
        """Σ_s F_s g(x − x_s) on the grid; chunks of sources in parallel, private grids."""
        import numba

        s = self.settings
        chunks = max(1, min(numba.get_num_threads(), sources.shape[0] // 256))
        grids = np.zeros((chunks,) + self.stokes.shape)
        KS.spread_chunks(sources, forces, s.alpha, self.lx, self.lz, s.nx, s.nz, self.ygrid,
                         s.support, self.h, s.image_cutoff, s.image_support, s.images, grids)
        return grids.sum(axis=0) if chunks > 1 else grids[0]

    def gather(self, field, targets) -> np.ndarray:
        """The field of :meth:`global_field` (on the gather grid) interpolated at the targets."""
        u = np.ascontiguousarray(field.transpose(0, 1, 3, 2))
        targets = np.ascontiguousarray(targets, dtype=float)
        out = np.empty_like(targets)
        KS.gather(u, targets, self.lx, self.lz, self.ygrid, self._ybw, self.settings.order, out)
        return out

    # ---- the Green interface ----------------------------------------------------
    def point_forces(self, targets, sources, forces, target_sources=None) -> np.ndarray:
        """Σ_s G_slit(x_t, x_s)·F_s (8πμ u), all periodic images included.

        ``target_sources[t] = s`` marks a target that is the source s itself:
        that term is the regular part (G_slit − S)(x_s, x_s)·F_s.
        """
        sources = np.ascontiguousarray(sources, dtype=float)
        forces = np.ascontiguousarray(forces, dtype=float)
        self.check_inside(sources, "a source")
        self.check_inside(targets, "a target")
        cells = self._cell_list(sources)
        return (self.local(targets, sources, forces, target_sources, cells)
                + self.gather(self.global_field(sources, forces, cells), targets))

    def dot(self, x0, xs, f) -> np.ndarray:
        x0, xs, f = (np.atleast_2d(np.asarray(a, float)) for a in (x0, xs, f))
        return np.array([self.point_forces(a[None], b[None], c[None])[0]
                         for a, b, c in zip(*np.broadcast_arrays(x0, xs, f))])

    def tensor(self, x0, xs) -> np.ndarray:
        """G_ij(x0, xs) column by column from :meth:`point_forces` (no closed form exists)."""
        x0 = np.asarray(x0, float)
        xs = np.asarray(xs, float)
        shape = np.broadcast_shapes(x0.shape, xs.shape)
        a = np.broadcast_to(x0, shape).reshape(-1, 3)
        b = np.broadcast_to(xs, shape).reshape(-1, 3)
        out = np.empty((a.shape[0], 3, 3))
        for p in range(a.shape[0]):
            for j in range(3):
                e = np.zeros((1, 3))
                e[0, j] = 1.0
                out[p, :, j] = self.point_forces(a[p:p + 1], b[p:p + 1], e)[0]
        return out.reshape(shape[:-1] + (3, 3))

    # ---- surfaces -----------------------------------------------------------------
    def add_regular(self, rule, targets, out) -> None:
        """Add Σ_q (G_slit − S)(x_t, x_q)·w_q f_q over the fixed-rule points of one surface.

        G_slit − S is regular at x_q = x_t (the singular Stokeslet is the
        driver's), so the fixed rule integrates it; used when a single surface
        is evaluated on its own (``SingleLayer(slit).velocity``).  A scene of
        capsules goes through :meth:`induced`, which sums all of them at once.
        """
        from ..greens import FREE_SPACE

        out += (self.point_forces(targets, rule.qx, rule.qf)
                - FREE_SPACE.point_forces(targets, rule.qx, rule.qf))

    def _stokeslet_layer(self, options):
        """The free-space single layer of the near corrections (one per quadrature options)."""
        from ..greens import FREE_SPACE
        from ..quadrature import SingleLayer

        if options not in self._stokeslet_layers:
            self._stokeslet_layers[options] = SingleLayer(FREE_SPACE, options)
        return self._stokeslet_layers[options]

    @staticmethod
    def _sphere(x, faces):
        from ..mesh import measures

        c = measures(x, faces).centroid
        return c, float(np.linalg.norm(x - c, axis=1).max())

    def near_pairs(self, surfaces, far_gap: float):
        """Pairs (i, j, shift) whose bounding spheres, j moved by its minimum-image
        ``shift`` in x and z, are within ``far_gap``; vectorised over all pairs."""
        spheres = [self._sphere(x, f) for x, f, *_ in surfaces]
        c = np.array([sp[0] for sp in spheres])
        r = np.array([sp[1] for sp in spheres])
        d = c[None, :, :] - c[:, None, :]                     # c_j − c_i
        shift = np.zeros_like(d)
        shift[..., 0] = -self.lx * np.round(d[..., 0] / self.lx)
        shift[..., 2] = -self.lz * np.round(d[..., 2] / self.lz)
        gap = np.linalg.norm(d + shift, axis=-1) - r[:, None] - r[None, :]
        np.fill_diagonal(gap, np.inf)
        return [(i, j, shift[i, j]) for i, j in zip(*np.nonzero(gap <= far_gap))]

    def hold(self, part: str | None) -> None:
        """What to hold over a time step: None (nothing: every stage in full), "all" (the
        global part), "far" (the global part less the free-space smooth flow of each surface's
        own and near partners' forces, summed afresh at every stage) or "others" (everything
        but each surface's own Stokeslet and wall-image quadratures, extrapolated in time:
        :meth:`_own_stage`); sets ``global_per_step`` and ``held_part``."""
        if part is not None and part not in HELD_PARTS:
            raise ValueError(f"slit held_part must be one of {', '.join(HELD_PARTS)}, got {part!r}")
        self.global_per_step = part is not None
        self.held_part = part or "all"
        self._step = None
        self._offset = 0.0
        self._refreshed_walls = None
        self.begin_step()

    #: an "others" hold extrapolates its velocities in time (False: held constant over the step)
    extrapolate = True
    #: an "others" hold refreshes at every stage the image quadrature of a wall that a surface
    #: is nearer than this (in a) at the step's first evaluation, where its stiff modes couple
    #: to their image; a farther wall's is held with the rest
    refresh_wall_gap = 1.0

    def begin_step(self, t: float | None = None, dt: float | None = None) -> None:
        # a step that continues the last one (its start the last's end) keeps the last held
        # velocities for the extrapolation of an "others" hold
        last = self._step
        follows = (t is not None and last is not None and None not in last
                   and last[0] + last[1] == t)
        self._previous = ((self._held, last[1], self._refreshed_walls)
                          if follows and self._held is not None else None)
        self._step = (t, dt)
        self._held = None
        self._held_pairs = None
        self._slope = None
        self._offset = 0.0

    def begin_stage(self, offset: float) -> None:
        self._offset = float(offset)

    def history(self) -> dict:
        """An "others" hold's velocities of the last step's first evaluation and that step's
        (t, dt): the next step's extrapolation, so that a resumed run steps as one never
        stopped."""
        if not (self.global_per_step and self.held_part == "others" and self._held is not None
                and self._step is not None and self._step[1] is not None):
            return {}
        return {"held": np.concatenate(self._held),
                "held_sizes": np.array([u.shape[0] for u in self._held]),
                "held_step": np.array(self._step, dtype=float),
                # whether each surface refreshes the wall y = 0, and y = h
                "held_walls": np.array([[w in ws for w in (0.0, self.h)]
                                        for ws in self._refreshed_walls], dtype=bool)}

    def restore_history(self, arrays: dict) -> None:
        self.begin_step()
        self._step = None
        # (a checkpoint without the refreshed walls: its held velocities are not used)
        if "held_walls" in arrays and self.global_per_step and self.held_part == "others":
            cut = np.cumsum(arrays["held_sizes"])[:-1]
            self._held = np.split(np.asarray(arrays["held"], dtype=float), cut)
            self._step = tuple(float(v) for v in arrays["held_step"])
            self._refreshed_walls = [[w for w, on in zip((0.0, self.h), row) if on]
                                     for row in arrays["held_walls"]]

    def _one_image_near(self, surfaces, pairs) -> bool:
        """Whether each near pair (and each surface with itself) has no other periodic image
        within the cutoff: bounding spheres |c_j + shift + image − c_i| − R_i − R_j ≥ r_c for
        the eight neighbouring images.  Then every node pair of theirs within the cutoff is
        at the pair's own image, and the local sum can leave it out by owner."""
        spheres = [self._sphere(x, f) for x, f, *_ in surfaces]
        rc = self.settings.cutoff
        steps = [np.array([a * self.lx, 0.0, b * self.lz])
                 for a in (-1, 0, 1) for b in (-1, 0, 1) if a or b]
        for i, j, shift in [(k, k, np.zeros(3)) for k in range(len(surfaces))] + list(pairs):
            (ci, ri), (cj, rj) = spheres[i], spheres[j]
            for step in steps:
                if np.linalg.norm(cj + shift + step - ci) - ri - rj < rc:
                    return False
        return True

    def _near_smooth(self, xs, fn, offs, pairs):
        """8πμ × the free-space smooth flow S_g of each surface's own nodal forces and those of
        its near partners (``pairs``: (i, j, shift), j's image at x_j + shift), at every node
        (``xs``, ``fn``: all surfaces' nodes and forces, surface k the rows offs[k]:offs[k+1]).

        A pair listed both ways, (i, j, shift) and (j, i, −shift), is summed once for both
        (:func:`~bie.slit._kernels.smooth_pairs`: S_g is even)."""
        import numba

        alpha = self.settings.alpha
        if self._smooth_table is None:
            self._smooth_table = KS.smooth_table(alpha, SMOOTH_TABLE_R2, SMOOTH_TABLE_INTERVALS)
        listed = {(i, j): np.asarray(shift, float) for i, j, shift in pairs}
        rows = [(k, k, (0.0, 0.0, 0.0), False) for k in range(len(offs) - 1)]
        for (i, j), shift in listed.items():
            back = listed.get((j, i))
            mutual = back is not None and np.array_equal(back, -shift)
            if mutual and i > j:
                continue                                # summed with (j, i)
            rows.append((i, j, shift, mutual))
        pi = np.array([r[0] for r in rows], dtype=np.int64)
        pj = np.array([r[1] for r in rows], dtype=np.int64)
        shift = np.array([r[2] for r in rows], dtype=float).reshape(-1, 3)
        both = np.array([r[3] for r in rows], dtype=np.bool_)
        chunks = max(1, min(numba.get_num_threads(), len(rows)))
        out = np.zeros((chunks, offs[-1], 3))
        KS.smooth_pairs(xs, fn, np.asarray(offs, dtype=np.int64), pi, pj, shift, both, alpha,
                        self._smooth_table, SMOOTH_TABLE_INTERVALS / SMOOTH_TABLE_R2, chunks, out)
        return out.sum(axis=0)

    def induced(self, single_layer, surfaces, far_gap: float):
        """Velocity on every surface from all of them, all periodic images included.

        u_t = Σ_n G_slit(x_t, x_n) F_n (nodal forces; the node's own term its
        regular part) + Σ_{surfaces j near t} [Q_j(S)(x_t) − Σ_{n∈j, n≠t} S(x_t − x_n) F_n]:
        the GGEM sum of all nodal point forces, corrected on the own surface and
        on near partners (nearest image) by the Stokeslet quadrature minus its
        point-force counterpart.  The regular remainder G_slit − S is thereby
        taken by the nodal rule, as the far field is in the free-space scenes,
        except for the walls' images: a surface within ``wall_gap`` (default:
        any distance) of a wall also gets [Q_i(I_w) − Σ_n I_w(x_t, x_n) F_n], I_w
        the Blake image system of that wall, integrated as the one-wall scenes do
        (fixed rule, adaptive about the mirror point), so the part of
        G_slit − S that is nearly singular at the wall is not left to the nodal
        rule; what remains, G_slit − S − I_w, is smooth at the wall.  Measured
        (wide slit H = 40, a steady Ca 0.2 capsule, nsub 2): the nodal rule alone
        moves the capsule's normal velocity by +1.8 % at y0 = 2 and −2 % at
        y0 = 3–4 against the one-wall quadrature; migration velocities are small
        residues of the image flow, so they amplify the quadrature's error.

        With ``global_per_step`` the global part (spreading, wall data, grid solve, gather)
        is computed at the first evaluation of a time step (:meth:`begin_step`) and its nodal
        velocities are reused by the later stages, node by node; the local part and the
        corrections follow every stage.  The held part lags the later stages' forces and
        relative positions by a fraction of the step: an error O(dt) in the smooth far field
        (``python -m benchmarks suspension multirate`` measures it and the time saved).  With
        ``held_part="far"`` only the far part is held: the free-space smooth flow S_g = S − S_l of
        each surface's own forces and of its near partners' (those of the step's first
        evaluation) is subtracted from the held velocities and summed afresh at every stage, so
        the forces that change the field most within a step are those of the stage.  At
        such a later stage the own and near pairs' nodal sums cancel: within the cutoff
        S_l + S_g − S = 0 (the local sum, the smooth sum, the corrections' point forces), beyond
        it −S_l, the GGEM's own truncation.  So where a near pair is one periodic image
        (:meth:`_one_image_near`), the later stages keep the first evaluation's near pairs and
        leave those sums out, the corrections then being the pairs' quadrature alone.
        """
        from ..greens import BlakeWall

        for i, s in enumerate(surfaces):
            self.check_inside(s[0], f"capsule {i}: a node")
        others = self.global_per_step and self.held_part == "others"
        if others and self._held is not None:
            return self._own_stage(single_layer, surfaces)
        xs = np.ascontiguousarray(np.concatenate([s[0] for s in surfaces]), dtype=float)
        fn = np.ascontiguousarray(np.concatenate([s[2] for s in surfaces]), dtype=float)
        sizes = [s[0].shape[0] for s in surfaces]
        offs = np.concatenate([[0], np.cumsum(sizes)])
        far_only = self.global_per_step and self.held_part == "far"
        hold_global = self.global_per_step and not others
        # a later stage of a far hold whose near pairs are one image each: the own and near pairs'
        # nodal sums cancel (below), so they are left out of the local sum and the corrections
        cancel = (far_only and self._held is not None
                  and self._one_image_near(surfaces, self._held_pairs))
        # the near corrections' pairs (and a far hold's): a later stage keeps the first's
        pairs = self._held_pairs if cancel else self.near_pairs(surfaces, far_gap)
        clock = time.perf_counter()
        cells = self._cell_list(xs)
        skip = None
        if cancel:
            owner = np.repeat(np.arange(len(surfaces)), sizes)
            marked = np.eye(len(surfaces), dtype=bool)
            for i, j, _ in pairs:
                marked[i, j] = True
            skip = (owner, marked)
        u = self.local(xs, xs, fn, np.arange(xs.shape[0]), cells, skip)
        clock = self._tick("local", clock)
        if hold_global and self._held is not None:
            # the nodes' smooth far-field velocity of the step's first evaluation: it moves with
            # them (the field gathered afresh at the advected nodes is off by their displacement,
            # up to γ̇H dt)
            clock = time.perf_counter()
            u = u + self._held
            if far_only and not cancel:
                # the surfaces whose forces change it most, their own and their near partners',
                # through S_g now (the pairs of the first evaluation, which the held part lacks)
                u = u + self._near_smooth(xs, fn, offs, self._held_pairs)
        else:
            field = self.global_field(xs, fn, cells)
            clock = time.perf_counter()
            far = self.gather(field, xs)
            if hold_global:
                self._held = far
                if far_only:
                    self._held_pairs = pairs
                    self._held = far - self._near_smooth(xs, fn, offs, self._held_pairs)
            u = u + far
        u = u / (8.0 * np.pi)
        clock = self._tick("gather", clock)
        stokes = self._stokeslet_layer(single_layer.options)
        out = [u[offs[i]:offs[i + 1]].copy() for i in range(len(surfaces))]
        rules, own_quad, walls = [], [], [[] for _ in surfaces]
        for i, (x, faces, f_n, tr) in enumerate(surfaces):
            # one element rule per surface: its own Stokeslet, its wall images, its near partners
            rule = stokes.rule(x, faces, tr)
            rules.append(rule)
            corr = stokes.layer(rule)
            if others:
                own_quad.append(corr.copy())
            if not cancel:
                own = np.empty_like(x)
                K.stokeslet_point_forces(x, np.arange(x.shape[0]), x, f_n, own)
                corr -= own / (8.0 * np.pi)
            clock = self._tick("self", clock)
            for wall in (0.0, self.h):
                if np.abs(x[:, 1] - wall).min() >= self.wall_gap:
                    continue
                img = np.zeros_like(x)
                BlakeWall(wall).add_regular(rule, x, img)
                pts = np.empty_like(x)
                K.blake_image_point_forces(wall, x, x, f_n, pts)
                corr += (img - pts) / (8.0 * np.pi)
                if others and np.abs(x[:, 1] - wall).min() < self.refresh_wall_gap:
                    own_quad[i] += img / (8.0 * np.pi)
                    walls[i].append(wall)
            out[i] += corr
            clock = self._tick("wall_images", clock)
        partners = {}
        for i, j, shift in pairs:
            partners.setdefault(j, []).append((i, shift))
        for j, near in partners.items():
            # the free-space Stokeslet is translation invariant: j's image moved by ``shift``
            # acts on x_i as j itself on x_i − shift, so j's own rule serves every image of it,
            # and the nodes of all of j's near partners are its targets in one call
            xt = np.ascontiguousarray(np.concatenate([surfaces[i][0] - shift
                                                      for i, shift in near]))
            xj, nj = surfaces[j][0], surfaces[j][2]
            # every node of i, as the free-space scenes do: correcting only the nodes within
            # far_gap of j's bounding sphere left the nodal rule's O(h²/d²) on the rest,
            # measured 1.4 % (nsub 2) and 3 % (nsub 1) of the pair-induced lateral velocity
            # at centre distance 2.4 against the free-space scene (tests/bie/test_suspension.py)
            du = stokes.layer(rules[j], targets=xt)
            if not cancel:
                du -= stokes.green.point_forces(xt, xj, nj) / (8.0 * np.pi)
            k = 0
            for i, _ in near:
                m = surfaces[i][0].shape[0]
                out[i] += du[k:k + m]
                k += m
        self._tick("near", clock)
        n = len(surfaces)
        if others:
            self._hold_others(out, own_quad, pairs, walls)
        return out, len(pairs), n * (n - 1) - len(pairs)

    def _hold_others(self, out, own, pairs, walls) -> None:
        """Hold, for the later stages of the step, every surface's velocity less its own
        surface's quadratures (its Stokeslet and the images of the walls it refreshes,
        ``walls``), and the rate at which it changed since the last step's first evaluation
        (:meth:`_own_stage`).  A surface whose refreshed walls changed since then has no rate
        (its held velocity lost or gained a wall's image): it is held for this step."""
        held = [u - q for u, q in zip(out, own)]
        self._held, self._held_pairs, self._refreshed_walls = held, pairs, walls
        prev = self._previous
        if (self.extrapolate and prev is not None and prev[1] and len(prev[0]) == len(held)
                and all(a.shape == b.shape for a, b in zip(prev[0], held))):
            self._slope = [(a - b) / prev[1] if w == pw else np.zeros_like(a)
                           for a, b, w, pw in zip(held, prev[0], walls, prev[2])]

    def _own_stage(self, single_layer, surfaces):
        """A later stage of an "others" hold: each surface's own Stokeslet and wall-image
        quadratures with the stage's forces, on the velocities held from the step's first
        evaluation (the other surfaces, the global part and the nodal sums), extrapolated to
        the stage's time by their change over the last step where there was one."""
        from ..greens import BlakeWall

        clock = time.perf_counter()
        stokes = self._stokeslet_layer(single_layer.options)
        out = []
        for i, (x, faces, f_n, tr) in enumerate(surfaces):
            rule = stokes.rule(x, faces, tr)
            u = stokes.layer(rule)
            clock = self._tick("self", clock)
            img = np.zeros_like(x)
            for wall in self._refreshed_walls[i]:
                BlakeWall(wall).add_regular(rule, x, img)
            u += img / (8.0 * np.pi)
            u += self._held[i]
            if self._slope is not None:
                u += self._offset * self._slope[i]
            out.append(u)
            clock = self._tick("wall_images", clock)
        n = len(surfaces)
        return out, len(self._held_pairs), n * (n - 1) - len(self._held_pairs)
