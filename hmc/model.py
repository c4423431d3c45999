"""The suspension model simulated by the sampler and the master equation, built from the tables.

Implements (Kumar & Graham 2012, "Formulation"; paper Figs. 3 and 4; docs/design.md
"hmc: the models"):

* the species present at floppy number fraction X_f: ``("s",)`` at X_f = 0,
  ``("f",)`` at X_f = 1, ``("s", "f")`` between;
* case transformations (the paper's control cases):
  A  unchanged;
  B  v^s, v^f -> (v^s + v^f)/2 and Delta^ss, Delta^ff -> (Delta^ss + Delta^ff)/2;
  C  all four Delta -> (Delta^ss + Delta^ff + Delta^sf + Delta^fs)/4;
* the suspension migration velocity (applied after the case):
  v^{alpha,s} = xi v^alpha + (1 - xi) sum_beta X_beta v^beta,
  xi = 1 the isolated-particle velocities, xi = 0 one velocity for all species;
* mixtures of any number of species (:func:`mixture`, case A): the same equations with
  the number fractions X_alpha of each species, sum_alpha X_alpha = 1, and the
  displacement Delta^{alpha beta} of every ordered pair.  The binary of stiff ``s`` and
  floppy ``f`` species at X_f is the mixture {s: 1 - X_f, f: X_f};
* species of other rest radii r_alpha (units of a): the centres of a species lie in
  [r_alpha, H - r_alpha] (its wall-contact planes), a pair collides for offsets
  |delta| <= delta_cut (r_alpha + r_beta)/(2a) (:func:`margio.tables.pair_cutoff`) at the
  rate sigma_ab gamma-dot |delta| / L with the cross-section factor
  sigma_ab = (r_alpha + r_beta)/(2a): the z-range over which two spheres meet grows with
  the sum of their radii, so n0 keeps its meaning, the number density per unit x-y area
  (times the collision z-range 2a) of a suspension of reference capsules, and the wall
  damping of a displacement is on the capsule's own radius (:func:`hmc._kernels.wall_factor`).
  In the suspension velocity's mean sum_beta X_beta v^beta(y) a species contributes, at
  heights beyond its own region, its velocity at its wall-contact plane (held constant: the
  mean stays continuous and piecewise linear); each species' v^{alpha,s} is then taken on
  its own region.  At equal radii a every factor is 1 and the model is the paper's.

Every curve is a piecewise-linear :class:`hmc.tables.Curve` and every combination of
curves exact on the union of their nodes (:func:`hmc.tables.combine`), so the sampler
and the master equation solve the same model.  The tables themselves (reading,
validation, interpolation) are :mod:`hmc.tables`'.
"""

from __future__ import annotations

from dataclasses import dataclass

from margio.tables import A_RADIUS, FLOPPY, PAIRS, SPECIES, STIFF, TableError, pair_cutoff

from .tables import Tables, accessible, check_names, combine, restrict


CASES = ("A", "B", "C")


@dataclass(frozen=True)
class Model:
    """The suspension model actually simulated (after case and xi mixing).

    ``species`` are the species present (of the binary: ``("s",)``, ``("f",)`` or
    ``("s", "f")``); ``velocity[sp]`` is v^{sp,s}(y) and ``displacement[a + b]`` is
    Delta^{ab}(delta) for ordered pairs of present species.  ``xf`` is the binary's
    floppy fraction (None for a :func:`mixture` of other species) and ``fraction`` the
    number fraction of each present species (None: the binary's, from ``xf``).
    ``radius`` is the rest radius of each present species (None: all a); ``delta_cut`` is
    the cut-off of a pair of radius-a capsules.
    """

    H: float
    delta_cut: float
    species: tuple
    xf: float
    xi: float
    case: str
    velocity: dict
    displacement: dict
    fraction: dict | None = None
    radius: dict | None = None

    @property
    def radii(self) -> dict:
        """Rest radius of each present species (units of a)."""
        r = self.radius or {}
        return {a: float(r.get(a, A_RADIUS)) for a in self.species}

    @property
    def equal_radii(self) -> bool:
        return len(set(self.radii.values())) == 1

    def cutoff(self, a, b) -> float:
        """Collision cut-off offset of the pair (a, b): delta_cut (r_a + r_b)/(2a)."""
        r = self.radii
        return self.delta_cut * pair_cutoff(r[a], r[b]) / pair_cutoff()

    def cross_section(self, a, b) -> float:
        """Collision-rate factor sigma_ab = (r_a + r_b)/(2a) of the pair (a, b)."""
        r = self.radii
        return (r[a] + r[b]) / (2.0 * A_RADIUS)

    @property
    def max_cutoff(self) -> float:
        return max(self.cutoff(a, b) for a in self.species for b in self.species)

    @property
    def fractions(self):
        """Number fraction of each present species."""
        if self.fraction is not None:
            return dict(self.fraction)
        return binary_fractions(self.xf)


def binary_fractions(xf) -> dict:
    """{s: 1 - X_f, f: X_f} of the binary; a dict of fractions is returned as a copy."""
    return dict(xf) if isinstance(xf, dict) else {STIFF: 1.0 - xf, FLOPPY: xf}


def present_species(xf: float) -> tuple:
    """Species present at floppy fraction xf."""
    if xf == 0.0:
        return (STIFF,)
    if xf == 1.0:
        return (FLOPPY,)
    return SPECIES


def required_species(xf: float, case: str) -> tuple:
    """Species whose tables a (xf, case) point needs (B and C mix both species)."""
    return present_species(xf) if case == "A" else SPECIES


def _need(d, key, kind, case):
    if key not in d:
        fname = f"migration_{key}.csv" if kind == "migration" else f"collision_{key}.csv"
        raise TableError(f"case {case} needs {fname}, which was not loaded (load species={SPECIES})")
    return d[key]


def case_transform(migration: dict, collision: dict, case: str, species=SPECIES):
    """Apply case A, B or C; returns new (migration, collision) dicts.

    Only the curves of ``species`` (the species present) are returned; the
    inputs they depend on must be present.
    """
    if case not in CASES:
        raise ValueError(f"case must be one of {CASES}, got {case!r}")
    pairs = [a + b for a in species for b in species]
    if case == "A":
        mig = {s: _need(migration, s, "migration", case) for s in species}
        col = {p: _need(collision, p, "collision", case) for p in pairs}
    elif case == "B":
        vbar = combine([_need(migration, s, "migration", case) for s in SPECIES], [0.5, 0.5])
        like = tuple(s + s for s in SPECIES)     # the pairs of like capsules
        dhom = combine([_need(collision, p, "collision", case) for p in like], [0.5, 0.5])
        mig = {s: vbar for s in species}
        col = {p: (dhom if p in like else _need(collision, p, "collision", case)) for p in pairs}
    else:
        dall = combine([_need(collision, p, "collision", case) for p in PAIRS], [0.25] * 4)
        mig = {s: _need(migration, s, "migration", case) for s in species}
        col = {p: dall for p in pairs}
    return mig, col


def mix_migration(migration: dict, xf, xi: float) -> dict:
    """v^{alpha,s} = xi v^alpha + (1 - xi) sum_beta X_beta v^beta (present species).

    ``xf``: the binary's floppy fraction, or a dict of the fraction of each species."""
    species = tuple(migration)
    frac = binary_fractions(xf)
    if len(species) == 1:
        return dict(migration)  # sum_beta X_beta v^beta = v^alpha for a pure suspension
    mean = combine([migration[s] for s in species], [frac[s] for s in species])
    return {s: combine([migration[s], mean], [xi, 1.0 - xi]) for s in species}


def check_fraction(xf, xi):
    """Refuse (ValueError) an X_f or a xi outside [0, 1]."""
    if not (isinstance(xf, (int, float)) and 0.0 <= xf <= 1.0):
        raise ValueError(f"X_f must be in [0, 1], got {xf}")
    if not (isinstance(xi, (int, float)) and 0.0 <= xi <= 1.0):
        raise ValueError(f"xi must be in [0, 1], got {xi}")


def suspension(tables: Tables, xf: float, xi: float, case: str = "A") -> Model:
    """Build the suspension :class:`Model` at floppy fraction ``xf``.

    Parameters
    ----------
    tables : Tables
    xf : float in [0, 1]
        Floppy number fraction; 0 or 1 is a pure suspension.
    xi : float in [0, 1]
        Migration mixing parameter (1: isolated-particle velocities).
    case : {"A", "B", "C"}
    """
    check_fraction(xf, xi)
    species = present_species(float(xf))
    mig, col = case_transform(tables.migration, tables.collision, case, species)
    vel = mix_migration(mig, float(xf), float(xi))
    return Model(H=tables.H, delta_cut=tables.delta_cut, species=species, xf=float(xf), xi=float(xi),
                 case=case, velocity=vel, displacement=col)


def mixture(migration: dict, collision: dict, fractions: dict, H: float, delta_cut: float,
            xi: float = 1.0, radii: dict | None = None) -> Model:
    """A suspension of any number of species (the paper's case A), as :class:`Model`.

    Parameters
    ----------
    migration : {name: Curve}
        Isolated-particle migration velocity v^alpha(y) of each species present.
    collision : {a + b: Curve}
        Displacement Delta^{ab}(delta) of a after colliding with b, for every ordered pair
        of species present (``a + b``: the two names joined).
    fractions : {name: float}
        Number fraction X_alpha of each species, in [0, 1], summing to 1; species of
        fraction 0 are absent (their curves are not needed).
    H, delta_cut : float
        Slit width and collision cut-off (units of a).
    xi : float in [0, 1]
        Migration mixing parameter (1: isolated-particle velocities).
    radii : {name: float} or None
        Rest radius of each species (units of a; missing: a).  Its migration curve must
        span its accessible region [r, H - r] and each pair's collision curve its cut-off.
    """
    names = check_names(fractions)
    frac = {}
    for a in names:
        x = fractions[a]
        if not (isinstance(x, (int, float)) and 0.0 <= x <= 1.0):
            raise ValueError(f"fraction of species {a!r} must be in [0, 1], got {x!r}")
        if x > 0:
            frac[a] = float(x)
    if not frac or abs(sum(frac.values()) - 1.0) > 1e-12:
        raise ValueError(f"species fractions must sum to 1, got {fractions}")
    check_fraction(0.0, xi)
    species = tuple(frac)
    missing = [a for a in species if a not in migration]
    missing += [a + b for a in species for b in species if a + b not in collision]
    if missing:
        raise TableError(f"the mixture needs the curves of {', '.join(missing)}")
    radius = None
    if radii:
        radius = {a: float(radii.get(a, A_RADIUS)) for a in species}
        for a, r in radius.items():
            if not (r > 0 and 2 * r < H):
                raise ValueError(f"radius of species {a!r} must be in (0, H/2 = {H / 2:g}), got {r!r}")
    mig = {a: migration[a] for a in species}
    col = {a + b: collision[a + b] for a in species for b in species}
    vel = mix_migration(mig, frac, float(xi))
    if radius is not None and len(set(radius.values())) > 1:
        # the mean over species spans the largest region: each species' velocity is on its own
        vel = {a: restrict(v, *accessible(H, radius[a])) for a, v in vel.items()}
    return Model(H=float(H), delta_cut=float(delta_cut), species=species, xf=None, xi=float(xi), case="A",
                 velocity=vel, displacement=col, fraction=frac, radius=radius)
