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
  floppy ``f`` species at X_f is the mixture {s: 1 - X_f, f: X_f}.

Every curve is a piecewise-linear :class:`hmc.tables.Curve` and every combination of
curves exact on the union of their nodes (:func:`hmc.tables.combine`), so the sampler
and the master equation solve the same model.  The tables themselves (reading,
validation, interpolation) are :mod:`hmc.tables`'.
"""

from __future__ import annotations

from dataclasses import dataclass

from margio.tables import PAIRS, SPECIES, TableError

from .tables import Tables, check_names, combine


CASES = ("A", "B", "C")


@dataclass(frozen=True)
class Model:
    """The suspension model actually simulated (after case and xi mixing).

    ``species`` are the species present (of the binary: ``("s",)``, ``("f",)`` or
    ``("s", "f")``); ``velocity[sp]`` is v^{sp,s}(y) and ``displacement[a + b]`` is
    Delta^{ab}(delta) for ordered pairs of present species.  ``xf`` is the binary's
    floppy fraction (None for a :func:`mixture` of other species) and ``fraction`` the
    number fraction of each present species (None: the binary's, from ``xf``).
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

    @property
    def fractions(self):
        """Number fraction of each present species."""
        if self.fraction is not None:
            return dict(self.fraction)
        return binary_fractions(self.xf)


def binary_fractions(xf) -> dict:
    """{s: 1 - X_f, f: X_f} of the binary; a dict of fractions is returned as a copy."""
    return dict(xf) if isinstance(xf, dict) else {"s": 1.0 - xf, "f": xf}


def present_species(xf: float) -> tuple:
    """Species present at floppy fraction xf."""
    if xf == 0.0:
        return ("s",)
    if xf == 1.0:
        return ("f",)
    return ("s", "f")


def required_species(xf: float, case: str) -> tuple:
    """Species whose tables a (xf, case) point needs (B and C mix both species)."""
    return present_species(xf) if case == "A" else SPECIES


def _need(d, key, kind, case):
    if key not in d:
        fname = f"migration_{key}.csv" if kind == "migration" else f"collision_{key}.csv"
        raise TableError(f"case {case} needs {fname}, which was not loaded (load species=('s', 'f'))")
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
        dhom = combine([_need(collision, p, "collision", case) for p in ("ss", "ff")], [0.5, 0.5])
        mig = {s: vbar for s in species}
        col = {p: (dhom if p in ("ss", "ff") else _need(collision, p, "collision", case)) for p in pairs}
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
            xi: float = 1.0) -> Model:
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
    mig = {a: migration[a] for a in species}
    col = {a + b: collision[a + b] for a in species for b in species}
    vel = mix_migration(mig, frac, float(xi))
    return Model(H=float(H), delta_cut=float(delta_cut), species=species, xf=None, xi=float(xi), case="A",
                 velocity=vel, displacement=col, fraction=frac)
