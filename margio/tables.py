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

Completeness:

* a collision table reaches δ_cut: its last offset is δ_cut (to :data:`TOL`);
* a migration table spans the accessible region: its first row lies within
  ``max(SPAN_TOL, one row spacing)`` of y = a and its last row as close to
  y = H − a (:data:`SPAN_TOL` = 0.25 a; the bie writer's grid ends one spacing
  inside each wall-contact plane).

Plausibility:

* Δ ≥ −:data:`DELTA_NEG_TOL` (a collision moves each capsule away from its
  partner) and Δ ≤ H − 2a (no displacement exceeds the accessible region;
  without H, :data:`DELTA_MAX_NO_H`);
* v_m does not point towards the nearer wall by more than
  :data:`VM_WALLWARD_TOL` (deformable capsules migrate away from walls), and
  |v_m| ≤ :data:`VM_MAX` γ̇a (no faster than the shear velocity across one radius).

Capsule size: a table is of one capsule radius r (of a collision table, the displaced
capsule's), a unless its sidecar records another ``radius``; its accessible region is
r ≤ y ≤ H − r (:func:`accessible`), its largest Δ H − 2r, and a pair of radii r_α, r_β is
cut off at δ_cut (r_α + r_β)/(2a) (:func:`pair_cutoff`).  :func:`read` refuses a table of
another radius than the reader's.

Provenance: :func:`write` with ``provenance`` also writes a sidecar
``<table>.json`` (:func:`meta_path`: the command, Ca, nsub, … that made the
table, its row count and the sha256 of the CSV file).  The sidecar is optional
on read; where it exists, :func:`read` refuses a table whose bytes no longer
match it (truncated, edited or replaced since it was written).
:func:`provenance` gives what a reader records (sha256 and the sidecar).

The slit: walls at y = 0 and y = H with H = 2a/(2a/H) (:func:`slit_width`);
capsule centres live in the accessible region [a, H − a] (:func:`accessible`).
"""
from __future__ import annotations

import csv
import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .files import atomic_path, csv_text

#: the paper's binary: the names its preset gives the stiff and the floppy species, and their pairs
#: (the six table files; docs/design.md); species of any other name are data of their own
SPECIES = ("s", "f")
STIFF, FLOPPY = SPECIES
PAIRS = tuple(a + b for a, b in ((STIFF, STIFF), (FLOPPY, FLOPPY), (STIFF, FLOPPY), (FLOPPY, STIFF)))
#: collision cut-off offset δ_cut (units of a; the paper's 2.5)
DELTA_CUT = 2.5
#: capsule rest radius, the unit of length
A_RADIUS = 1.0
#: tolerance of the range rules (round-off of written tables)
TOL = 1e-9
#: a migration table's first (last) row lies within max(SPAN_TOL, one row spacing) of a (H − a)
SPAN_TOL = 0.25
#: most negative displacement Δ/a accepted (BI round-off at large offsets; Δ is > 0 physically)
DELTA_NEG_TOL = 0.01
#: largest |Δ|/a accepted when the slit width is not known (otherwise H − 2a)
DELTA_MAX_NO_H = 10.0
#: largest wall-ward migration velocity v_m/(γ̇a) accepted (round-off near the centreline)
VM_WALLWARD_TOL = 1e-4
#: largest |v_m|/(γ̇a) accepted
VM_MAX = 1.0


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


def accessible(H: float, radius: float = A_RADIUS) -> tuple:
    """The accessible region [r, H − r] of the centres of capsules of rest radius r (default
    a) in a slit of width H."""
    return radius, H - radius


def pair_cutoff(radius_a: float = A_RADIUS, radius_b: float = A_RADIUS) -> float:
    """The collision cut-off offset of a pair of radii r_α, r_β: δ_cut (r_α + r_β)/(2a), the
    paper's 2.5a at equal radii a, the same multiple of the contact distance r_α + r_β."""
    return DELTA_CUT * (radius_a + radius_b) / (2.0 * A_RADIUS)


def _kind(kind) -> Kind:
    if isinstance(kind, Kind):
        return kind
    try:
        return KINDS[kind]
    except KeyError:
        raise ValueError(f"unknown table kind {kind!r}; one of {sorted(KINDS)}") from None


def check(kind, x, v, H: float | None = None, delta_cut: float = DELTA_CUT, where: str = "table",
          lines=None, radius: float = A_RADIUS) -> None:
    """Apply the contract's rules to a table's columns; raise :class:`TableError` naming the rule.

    ``H``: slit width, needed for migration tables.  ``lines``: the file line of
    each row, for the messages (default: row numbers counted from the header, line 1).
    ``radius``: the rest radius of the table's capsule (the displaced one of a collision
    table): its accessible region and largest displacement.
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
        lo, hi = accessible(H, radius)
        for yy, n in zip(x, lines):
            if not (0.0 < yy < H):
                raise TableError(f"{where}: line {n}: y={yy!r} outside the slit 0<y<H={H:.6g}")
            if not (lo - TOL <= yy <= hi + TOL):
                raise TableError(f"{where}: line {n}: y={yy!r} outside the accessible region "
                                 f"r<=y<=H-r=[{lo:g}, {hi:.6g}] (capsule radius r={radius:g})")
        reach = max(SPAN_TOL, float(np.max(np.diff(x))) * (1 + 1e-6))
        if x[0] - lo > reach or hi - x[-1] > reach:
            raise TableError(f"{where}: rows span y={x[0]:.6g}..{x[-1]:.6g}, not the accessible region "
                             f"[{lo:g}, {hi:.6g}] (incomplete table: the ends must lie within "
                             f"max({SPAN_TOL:g}, one row spacing)={reach:.3g} of r and H-r)")
        wallward = v * np.sign(x - 0.5 * H)  # > 0: towards the nearer wall
        for i in np.flatnonzero(wallward > VM_WALLWARD_TOL)[:1]:
            raise TableError(f"{where}: line {lines[i]}: vm={v[i]!r} at y={x[i]!r} points towards the "
                             f"nearer wall (implausible: capsules migrate away from walls; "
                             f"tolerance {VM_WALLWARD_TOL:g})")
        for i in np.flatnonzero(np.abs(v) > VM_MAX)[:1]:
            raise TableError(f"{where}: line {lines[i]}: |vm|={abs(v[i])!r} > {VM_MAX:g} (implausible: "
                             f"faster than the shear velocity across one radius; wrong units?)")
    else:
        for dd, n in zip(x, lines):
            if not (0.0 < dd <= delta_cut + TOL):
                raise TableError(f"{where}: line {n}: delta={dd!r} outside "
                                 f"0<delta<=delta_cut={delta_cut}")
        if x[-1] < delta_cut - TOL:
            raise TableError(f"{where}: last offset delta={x[-1]!r} does not reach delta_cut={delta_cut} "
                             f"(incomplete table: it must end at delta_cut)")
        dmax = DELTA_MAX_NO_H if H is None else H - 2 * radius
        for i in np.flatnonzero(v < -DELTA_NEG_TOL)[:1]:
            raise TableError(f"{where}: line {lines[i]}: Delta={v[i]!r} < -{DELTA_NEG_TOL:g} (implausible: "
                             f"a collision moves a capsule away from its partner, Delta >= 0)")
        for i in np.flatnonzero(v > dmax)[:1]:
            raise TableError(f"{where}: line {lines[i]}: Delta={v[i]!r} > {dmax:.4g} (implausible: larger "
                             f"than the accessible region; wrong units?)")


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


def meta_path(path) -> Path:
    """The provenance sidecar of a table: ``collision_sf.csv`` → ``collision_sf.json``."""
    return Path(path).with_suffix(".json")


def sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def sha256_file(path) -> str:
    """sha256 (hex) of a file's bytes."""
    return sha256_bytes(Path(path).read_bytes())


def _read_meta(path, where):
    mp = meta_path(path)
    if not mp.is_file():
        return None
    try:
        meta = json.loads(mp.read_text())
    except (OSError, ValueError) as e:
        raise TableError(f"{where}: its provenance sidecar {mp} is not readable JSON ({e}); "
                         f"rewrite the table, or delete the sidecar to use the table as it is") from None
    if not isinstance(meta, dict) or not isinstance(meta.get("sha256"), str):
        raise TableError(f"{where}: its provenance sidecar {mp} has no 'sha256'; rewrite the table, "
                         f"or delete the sidecar to use the table as it is")
    return meta


def _check_meta(path, meta, where):
    """The table's bytes must be those its sidecar declares (checked before its rows are parsed)."""
    if meta is None:
        return
    mp = meta_path(path)
    if sha256_file(path) == meta["sha256"]:
        return
    try:
        rows = f"has {parse(path, _kind(meta.get('kind', 'collision')))[0].size} data rows"
    except (TableError, ValueError):
        rows = "no longer parses"
    raise TableError(f"{where}: sha256 differs from its sidecar {mp}: it {rows}, the sidecar declares "
                     f"{meta.get('rows', '?')} (truncated, edited or replaced since "
                     f"`{meta.get('command', '?')}` wrote it); rerun the rule, or delete the sidecar to "
                     f"use the table as it is")


def read(path, kind, H: float | None = None, delta_cut: float = DELTA_CUT,
         radius: float = A_RADIUS):
    """Read and validate a table file: (x, v).  Every rule of the contract applies.

    Where a provenance sidecar (:func:`meta_path`) exists, the file's sha256 must
    be the one it declares, and its capsule radius (``radius``; a sidecar without one
    is of radius a) the one the reader expects.
    """
    k = _kind(kind)
    path = Path(path)
    if path.is_file():
        where = f"{path} (produced by workflow rule `{k.rule}`)"
        meta = _read_meta(path, where)
        _check_meta(path, meta, where)
        made = table_radius(meta)
        if abs(made - radius) > TOL * max(1.0, radius):
            raise TableError(f"{where}: a table of capsules of radius {made:g} (its sidecar), but the "
                             f"reader's capsules have radius {radius:g}")
    x, v, lines, where = parse(path, k)
    check(k, x, v, H, delta_cut, where, lines, radius)
    return x, v


def table_radius(meta: dict | None) -> float:
    """The rest radius of a table's capsule as its sidecar records it (``radius``: of a
    collision table, the displaced capsule's); a where the sidecar or the record is
    absent."""
    if not meta:
        return A_RADIUS
    if "radius" in meta:
        return float(meta["radius"])
    return A_RADIUS


def provenance(path) -> dict:
    """What a reader records about a table it read: ``{"sha256": ..., "made_by": sidecar or None}``."""
    meta = _read_meta(path, str(path))
    made_by = None if meta is None else {k: v for k, v in meta.items() if k != "sha256"}
    return {"sha256": sha256_file(path), "made_by": made_by}


def write(path, kind, x, v, H: float | None = None, delta_cut: float = DELTA_CUT,
          provenance: dict | None = None, radius: float = A_RADIUS) -> None:
    """Check the table against the contract, then write it atomically (header row, CSV_FORMAT).

    Parameters
    ----------
    path : path
        The CSV file.
    kind : {"migration", "collision"} or Kind
    x, v : array_like
        The two columns.
    H : float, optional
        Slit width (needed for migration tables; bounds Δ of collision tables).
    delta_cut : float
        Collision cut-off the table must reach (:func:`pair_cutoff` of the pair's radii).
    radius : float
        Rest radius of the table's capsule (the displaced one of a collision table),
        recorded in the sidecar as ``radius``.
    provenance : dict, optional
        What made the table (command, Ca, nsub, ...).  Written with the row count,
        the columns and the CSV's sha256 to the sidecar :func:`meta_path`; without
        it a sidecar left by an earlier write is removed (it would no longer match).
    """
    k = _kind(kind)
    check(k, x, v, H, delta_cut, where=f"{path} (not written)", radius=radius)
    x = np.asarray(x, float)
    v = np.asarray(v, float)
    text = csv_text(path, k.columns, zip(x, v))
    mp = meta_path(path)
    if provenance is None:
        with atomic_path(path) as tmp:
            tmp.write_text(text)
        if mp.is_file():
            mp.unlink()
        return
    meta = {"table": Path(path).name, "kind": k.name, "columns": list(k.columns), "rows": int(x.size),
            "range": [float(x[0]), float(x[-1])], "radius": float(radius), **provenance,
            "sha256": sha256_bytes(text.encode())}
    with atomic_path(path) as tmp, atomic_path(mp) as tmp_meta:
        tmp.write_text(text)
        tmp_meta.write_text(json.dumps(meta, indent=1, allow_nan=False) + "\n")
