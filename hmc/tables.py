"""Input tables of the margination model: read, validated and interpolated.

Implements (Kumar & Graham 2012, "Formulation" and "Pair collisions and wall
induced migration"; docs/design.md "Tables" and "hmc: the models"):

* the six CSV tables ``migration_<s|f>.csv`` (columns ``y,vm``) and
  ``collision_<ss|ff|sf|fs>.csv`` (columns ``delta,Delta``), read and validated by
  the table contract :mod:`margio.tables` (the same rules the bie writer applies);
* interpolation: piecewise linear through the table points (default) or monotone
  cubic (PCHIP, Fritsch & Carlson 1980) resampled on a fine grid.  Both end up as a
  piecewise-linear :class:`Curve`, the only representation the sampler and the
  master equation see, so that both solve exactly the same model;
* antisymmetrisation of v_m about the centreline:
  v(y) <- [v(y) - v(H - y)] / 2 on a node set symmetric about H/2;
  beyond the tabulated range v_m is extrapolated linearly to the wall-contact
  planes y = r and y = H - r of the species' radius r (a by default);
* collision displacement Delta(delta) on 0 <= delta <= delta_cut (of a pair of radii
  r_a, r_b: :func:`margio.tables.pair_cutoff`, delta_cut (r_a + r_b)/(2a)): extrapolated
  linearly from the first two offsets down to delta = 0 (as v_m is to the walls;
  the BI runs show Delta linear in delta as delta -> 0: Delta^ss at nsub 2 rises by
  0.027 from 0.125 to 0.0625 and by 0.013 from 0.0625 to 0.03125), held constant
  above the last one, and Delta = 0 for delta > delta_cut (the rate is zero there);
* wall damping factor of collision displacements
  eta(y) = 1 - exp(-(d_w - r)/r),  d_w = min(y, H - y): defined once, in
  :func:`hmc._kernels.wall_factor` (the sampler's kernel and the master equation use it).

The suspension model built from them (cases, xi mixing) is :mod:`hmc.model`.

Units: lengths in a (so a = 1), velocities in gamma-dot a.  Species ``s`` (stiff)
and ``f`` (floppy); X_f is the floppy number fraction.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from margio import tables as contract
from margio.tables import (A_RADIUS, DELTA_CUT, PAIRS, SPECIES, TableError,  # noqa: F401 (re-exported)
                           accessible, slit_width)

_TOL = contract.TOL

MIGRATION_RULE = contract.MIGRATION.rule
COLLISION_RULE = contract.COLLISION.rule


@dataclass(frozen=True)
class Curve:
    """Piecewise-linear function through nodes ``x`` (strictly increasing).

    Outside ``[x[0], x[-1]]`` it is held constant (``np.interp``); callers build
    curves whose nodes span the whole domain they are used on.
    """

    x: np.ndarray
    v: np.ndarray

    def __post_init__(self):
        x = np.ascontiguousarray(self.x, dtype=float)
        v = np.ascontiguousarray(self.v, dtype=float)
        if x.ndim != 1 or x.shape != v.shape or x.size < 2:
            raise ValueError("Curve needs two 1-D arrays of equal length >= 2")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(v))):
            raise ValueError("Curve nodes/values must be finite")
        if np.any(np.diff(x) <= 0):
            raise ValueError("Curve nodes must be strictly increasing")
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "v", v)

    def __call__(self, q):
        return np.interp(q, self.x, self.v)


def merge_nodes(*arrays, tol=_TOL) -> np.ndarray:
    """Sorted union of node arrays, nodes closer than ``tol`` to the previous kept one merged.

    Unions like x ∪ (H - x) produce pairs 1e-15 apart; the sampler would treat
    each as a segment of its own (a slope from a difference of rounding errors
    and an extra crossing, with a log, for every particle passing it).
    """
    x = np.unique(np.concatenate([np.ravel(a) for a in arrays]))
    if x.size < 2:
        return x
    keep = np.ones(x.size, dtype=bool)
    last = x[0]
    for k in range(1, x.size):
        if x[k] - last < tol:
            keep[k] = False
        else:
            last = x[k]
    if not keep[-1]:            # keep the end node itself (the wall-contact plane)
        keep[np.flatnonzero(keep)[-1]] = False
        keep[-1] = True
    return x[keep]


def restrict(curve: Curve, lo: float, hi: float) -> Curve:
    """The curve on [lo, hi] only: its nodes inside, and its values at lo and hi as the end nodes
    (exact: the curve is linear between its nodes)."""
    inner = curve.x[(curve.x > lo + _TOL) & (curve.x < hi - _TOL)]
    x = np.concatenate([[lo], inner, [hi]])
    return Curve(x, curve(x))


def combine(curves, weights) -> Curve:
    """Exact linear combination sum_i w_i c_i of piecewise-linear curves.

    The result lives on the union of the nodes, where every input is linear in
    between, so the combination is exact (no resampling error).
    """
    x = merge_nodes(*[c.x for c in curves])
    v = sum(w * c(x) for c, w in zip(curves, weights))
    return Curve(x, v)


@dataclass(frozen=True)
class Tables:
    """Validated, interpolated tables for a slit of width ``H``.

    ``migration[sp]`` is the antisymmetrised isolated-particle v_m on
    ``[r, H - r]`` (r the species' radius, 1 by default); ``collision[pair]`` is Delta on
    ``[0, cut-off of the pair]``.  Only the species passed to :func:`load_tables` are present;
    ``radius`` (None: all a) is the radius of each, as declared to :func:`load_tables`.
    """

    H: float
    delta_cut: float
    species: tuple
    migration: dict = field(default_factory=dict)
    collision: dict = field(default_factory=dict)
    interp: str = "linear"
    folder: str = ""
    radius: dict | None = None


def _interpolant(x, v, interp, lo, hi, n_resample):
    """Curve on [lo, hi]: linear through the points (linear extrapolation) or PCHIP."""
    if interp == "linear":
        nodes = np.unique(np.concatenate([[lo], x[(x > lo) & (x < hi)], [hi]]))
        val = np.interp(nodes, x, v)
        # linear extrapolation with the end segments (np.interp would hold constant)
        left, right = nodes < x[0], nodes > x[-1]
        val[left] = v[0] + (nodes[left] - x[0]) * (v[1] - v[0]) / (x[1] - x[0])
        val[right] = v[-1] + (nodes[right] - x[-1]) * (v[-1] - v[-2]) / (x[-1] - x[-2])
        return nodes, val
    if interp == "pchip":
        from scipy.interpolate import PchipInterpolator

        nodes = np.linspace(lo, hi, n_resample)
        return nodes, PchipInterpolator(x, v, extrapolate=True)(nodes)
    raise ValueError(f"interp must be 'linear' or 'pchip', got {interp!r}")


def migration_curve(y, vm, H, interp="linear", n_resample=2049, radius=A_RADIUS) -> Curve:
    """Antisymmetrised v_m on [r, H - r] (r = ``radius``) from table points (y, vm)."""
    lo, hi = accessible(H, radius)
    nodes, val = _interpolant(y, vm, interp, lo, hi, n_resample)
    f = Curve(nodes, val)
    # symmetric node set so that the antisymmetric part is exactly piecewise linear
    sym = merge_nodes(nodes, H - nodes)
    sym = sym[(sym >= lo - _TOL) & (sym <= hi + _TOL)]
    sym[0], sym[-1] = lo, hi
    anti = 0.5 * (f(sym) - f(H - sym))
    return Curve(sym, anti)


def collision_curve(delta, Delta, delta_cut, interp="linear", n_resample=513) -> Curve:
    """Delta on [0, delta_cut]: linear to delta = 0 below the first offset, constant above the last."""
    nodes, val = _interpolant(delta, Delta, interp, delta[0], delta[-1], n_resample)
    if nodes[0] > 0:
        d0 = val[0] - nodes[0] * (val[1] - val[0]) / (nodes[1] - nodes[0])
        nodes, val = np.concatenate([[0.0], nodes]), np.concatenate([[d0], val])
    if nodes[-1] < delta_cut:
        nodes, val = np.concatenate([nodes, [delta_cut]]), np.concatenate([val, [val[-1]]])
    return Curve(nodes, val)


def check_names(names) -> tuple:
    """Species names: non-empty strings of which none begins another, so that the pair keys
    ``a + b`` of :class:`Model` name one ordered pair each.  Returns them as a tuple."""
    names = tuple(names)
    for a in names:
        if not (isinstance(a, str) and a):
            raise ValueError(f"a species name must be a non-empty string, got {a!r}")
    for a in names:
        for b in names:
            if a != b and b.startswith(a):
                raise ValueError(f"species names {a!r} and {b!r}: one begins the other, so the pair "
                                 f"names {a!r}+... would be ambiguous")
    if len(set(names)) != len(names):
        raise ValueError(f"repeated species names: {names}")
    return names


def load_tables(folder, confinement, species=SPECIES, interp="linear", delta_cut=DELTA_CUT,
                radii=None) -> Tables:
    """Load and validate the tables of ``species`` from ``folder``.

    Parameters
    ----------
    folder : path
        Folder holding ``migration_<sp>.csv`` and ``collision_<ab>.csv``.
    confinement : float
        2a/H; H = 2/confinement.
    species : tuple of str
        The species whose tables are read: of the binary, ``("s",)`` or ``("f",)`` loads
        only that species' two files (pure suspension, case A), ``("s", "f")`` all six; any
        other names (:func:`check_names`) their migration table each and the
        collision table of every ordered pair.
    interp : {"linear", "pchip"}
    delta_cut : float
        Collision cut-off offset of a pair of radius-a capsules (2.5 a in the paper); a pair of
        radii r_a, r_b has delta_cut (r_a + r_b)/(2a).
    radii : {name: float} or None
        Rest radius of each species (units of a; missing: a).  A table whose sidecar records
        another radius is refused; a migration table must lie in [r, H - r].

    Raises
    ------
    TableError
        Missing file, missing column, non-number/NaN/inf, non-increasing
        abscissa, y outside [a, H - a] or delta outside (0, delta_cut].
    """
    folder = Path(folder)
    H = slit_width(confinement)
    species = tuple(species)
    if not species:
        raise ValueError("no species to load")
    if set(species) <= set(SPECIES):
        if len(set(species)) != len(species):
            raise ValueError(f"repeated species {species}")
        species = tuple(s for s in SPECIES if s in species)
    else:
        check_names(species)
    unknown = sorted(set(radii or {}) - set(species))
    if unknown:
        raise ValueError(f"radii given for species not loaded: {unknown}")
    r = {sp: float((radii or {}).get(sp, A_RADIUS)) for sp in species}
    for sp, x in r.items():
        if not (x > 0 and 2 * x < H):
            raise ValueError(f"radius of species {sp!r} must be in (0, H/2 = {H / 2:g}), got {x!r}")
    mig, col = {}, {}
    for sp in species:
        y, vm = contract.read(folder / contract.MIGRATION.filename(sp), contract.MIGRATION, H, radius=r[sp])
        mig[sp] = migration_curve(y, vm, H, interp, radius=r[sp])
    for a in species:
        for b in species:
            cut = delta_cut * contract.pair_cutoff(r[a], r[b]) / contract.pair_cutoff()
            d, D = contract.read(folder / contract.COLLISION.filename(a + b), contract.COLLISION,
                                 delta_cut=cut, radius=r[a])
            col[a + b] = collision_curve(d, D, cut, interp)
    return Tables(H=H, delta_cut=float(delta_cut), species=species, migration=mig, collision=col,
                  interp=interp, folder=str(folder), radius=dict(r) if radii else None)


