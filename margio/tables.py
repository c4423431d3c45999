"""The bie → hmc table contract (docs/design.md, "Tables").

Two kinds of table, one CSV file each, header row, nondimensional (lengths in
the capsule radius a, velocities in γ̇a):

* ``migration_<species>.csv``, columns ``y,vm``: capsule-centre height in the
  slit, strictly increasing, inside the accessible region a ≤ y ≤ H − a, and the
  migration velocity v_m/(γ̇a) (> 0 towards +y);
* ``collision_<alpha><beta>.csv``, columns ``delta,Delta``: the initial offset
  |δ|/a, strictly increasing in 0 < δ ≤ δ_cut, and the net cross-stream
  displacement Δ^{αβ}/a of particle α after colliding with β (> 0 away from the
  partner).

Rules common to both: the named columns exist, every value is a finite
number, at least two rows.  :func:`read` applies them to a file and names the
file, the line and the rule that failed; :func:`write` applies the same
:func:`check` before anything is written, so the writer (bie) cannot produce a
table that the reader (hmc) refuses.

The slit: walls at y = 0 and y = H with H = 2a/(2a/H) (:func:`slit_width`);
capsule centres live in the accessible region [a, H − a] (:func:`accessible`).
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .files import write_csv

SPECIES = ("s", "f")
PAIRS = ("ss", "ff", "sf", "fs")
#: collision cut-off offset δ_cut (units of a; the paper's 2.5)
DELTA_CUT = 2.5
#: capsule rest radius, the unit of length
A_RADIUS = 1.0
#: tolerance of the range rules (round-off of written tables)
TOL = 1e-9


class TableError(ValueError):
    """A table is missing or invalid; the message names file, line and rule."""


@dataclass(frozen=True)
class Kind:
    """One kind of table: its file-name prefix, columns and the workflow rule that writes it."""

    name: str
    columns: tuple
    rule: str

    def filename(self, key: str) -> str:
        return f"{self.name}_{key}.csv"


MIGRATION = Kind("migration", ("y", "vm"), "migration_table")
COLLISION = Kind("collision", ("delta", "Delta"), "collision_table")
KINDS = {k.name: k for k in (MIGRATION, COLLISION)}


def slit_width(confinement: float) -> float:
    """H = 2a / (2a/H) in units of a."""
    if not (isinstance(confinement, (int, float)) and 0 < confinement < 1):
        raise ValueError(f"confinement 2a/H must be in (0, 1), got {confinement}")
    return 2.0 / confinement


def accessible(H: float) -> tuple:
    """The accessible region [a, H − a] of capsule centres in a slit of width H."""
    return A_RADIUS, H - A_RADIUS


def _kind(kind) -> Kind:
    if isinstance(kind, Kind):
        return kind
    try:
        return KINDS[kind]
    except KeyError:
        raise ValueError(f"unknown table kind {kind!r}; one of {sorted(KINDS)}") from None


def check(kind, x, v, H: float | None = None, delta_cut: float = DELTA_CUT, where: str = "table",
          lines=None) -> None:
    """Apply the contract's rules to a table's columns; raise :class:`TableError` naming the rule.

    ``H``: slit width, needed for migration tables.  ``lines``: the file line of
    each row, for the messages (default: row numbers counted from the header, line 1).
    """
    k = _kind(kind)
    x = np.asarray(x, dtype=float)
    v = np.asarray(v, dtype=float)
    lines = list(lines) if lines is not None else list(range(2, x.size + 2))
    c0, c1 = k.columns
    if x.ndim != 1 or x.shape != v.shape:
        raise TableError(f"{where}: columns '{c0}' and '{c1}' must be 1-D and of equal length")
    if x.size < 2:
        raise TableError(f"{where}: needs at least 2 data rows, found {x.size}")
    for col, arr in ((c0, x), (c1, v)):
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise TableError(f"{where}: line {lines[bad[0]]}: column '{col}' is {arr[bad[0]]} "
                             f"(NaN/inf not allowed)")
    steps = np.flatnonzero(np.diff(x) <= 0)
    if steps.size:
        i = steps[0] + 1
        raise TableError(f"{where}: line {lines[i]}: {c0}={x[i]!r} not greater than previous "
                         f"{x[i - 1]!r} ({c0} must be strictly increasing)")
    if k is MIGRATION:
        if H is None:
            raise ValueError("a migration table needs the slit width H")
        lo, hi = accessible(H)
        for yy, n in zip(x, lines):
            if not (0.0 < yy < H):
                raise TableError(f"{where}: line {n}: y={yy!r} outside the slit 0<y<H={H:.6g}")
            if not (lo - TOL <= yy <= hi + TOL):
                raise TableError(f"{where}: line {n}: y={yy!r} outside the accessible region "
                                 f"a<=y<=H-a=[{lo:g}, {hi:.6g}]")
    else:
        for dd, n in zip(x, lines):
            if not (0.0 < dd <= delta_cut + TOL):
                raise TableError(f"{where}: line {n}: delta={dd!r} outside "
                                 f"0<delta<=delta_cut={delta_cut}")


def parse(path, kind):
    """Read the two named columns of a table file: (x, v, lines, where).

    Checks the file-level rules (exists, header with the columns, numbers);
    :func:`read` adds the range rules.
    """
    k = _kind(kind)
    path = Path(path)
    where = f"{path} (produced by workflow rule `{k.rule}`)"
    if not path.is_file():
        raise TableError(f"missing table {where}")
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        raise TableError(f"{where}: line 1: empty file, expected header {','.join(k.columns)}")
    header = [c.strip() for c in rows[0]]
    idx = []
    for c in k.columns:
        if c not in header:
            raise TableError(f"{where}: line 1: missing column '{c}' (header is {','.join(header)})")
        idx.append(header.index(c))
    data, lines = [], []
    for n, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue  # tolerate blank lines (e.g. a trailing newline)
        vals = []
        for c, i in zip(k.columns, idx):
            try:
                s = row[i].strip()
                val = float(s)
            except (IndexError, ValueError):
                raise TableError(f"{where}: line {n}: column '{c}' is not a number: {row!r}") from None
            if not math.isfinite(val):
                raise TableError(f"{where}: line {n}: column '{c}' is {s} (NaN/inf not allowed)")
            vals.append(val)
        data.append(vals)
        lines.append(n)
    arr = np.array(data, dtype=float).reshape(-1, 2)
    return arr[:, 0], arr[:, 1], lines, where


def read(path, kind, H: float | None = None, delta_cut: float = DELTA_CUT):
    """Read and validate a table file: (x, v).  Every rule of the contract applies."""
    x, v, lines, where = parse(path, kind)
    check(kind, x, v, H, delta_cut, where, lines)
    return x, v


def write(path, kind, x, v, H: float | None = None, delta_cut: float = DELTA_CUT) -> None:
    """Check the table against the contract, then write it atomically (header row, CSV_FORMAT)."""
    k = _kind(kind)
    check(k, x, v, H, delta_cut, where=f"{path} (not written)")
    write_csv(path, k.columns, zip(np.asarray(x, float), np.asarray(v, float)))
