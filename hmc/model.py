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
  xi = 1 the isolated-particle velocities, xi = 0 one velocity for all species.

Every curve is a piecewise-linear :class:`hmc.tables.Curve` and every combination of
curves exact on the union of their nodes (:func:`hmc.tables.combine`), so the sampler
and the master equation solve the same model.  The tables themselves (reading,
validation, interpolation) are :mod:`hmc.tables`'.
"""

from __future__ import annotations

from dataclasses import dataclass

from margio.tables import PAIRS, SPECIES, TableError

from .tables import Tables, combine


CASES = ("A", "B", "C")


@dataclass(frozen=True)
class Model:
    """The suspension model actually simulated (after case and xi mixing).

    ``species`` are the species present (``("s",)``, ``("f",)`` or ``("s", "f")``);
    ``velocity[sp]`` is v^{sp,s}(y) and ``displacement[ab]`` is Delta^{ab}(delta)
    for ordered pairs of present species.
    """

    H: float
    delta_cut: float
    species: tuple
    xf: float
    xi: float
    case: str
    velocity: dict
    displacement: dict

    @property
    def fractions(self):
        """Number fraction of each present species."""
        return {"s": 1.0 - self.xf, "f": self.xf}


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


def mix_migration(migration: dict, xf: float, xi: float) -> dict:
    """v^{alpha,s} = xi v^alpha + (1 - xi) sum_beta X_beta v^beta (present species)."""
    species = tuple(migration)
    frac = {"s": 1.0 - xf, "f": xf}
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
