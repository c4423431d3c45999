"""The suspension run folder: the contract between ``python -m bie suspension``, which writes it,
and ``hmc`` (the B statistics), the workflow and the benchmarks, which read it.

A run folder holds

- ``series.csv``: one row per capsule per record, columns :data:`SERIES_COLUMNS` (strain,
  capsule index, species index 0 stiff / 1 floppy, the centroid x, y, z unwrapped, Taylor D),
  every record listing every capsule once, in order, appended as the run goes;
- ``checkpoint.npz``: the solver state and its JSON ``meta`` record (strain, steps, the
  configuration, the sessions' history; :func:`margio.files.checkpoint_meta`);
- ``summary.json``: written when a session ends, with its ``status`` (:func:`run_status`);
- ``provenance.json`` in a copy of a run (``python -m benchmarks tools copy-runs``) instead of the others'
  records of how it was made (:func:`run_record`);
- ``snapshots.pvd`` and its frames when asked for.

A resumed run keeps the series up to its checkpoint (:func:`series_up_to`).
"""
from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import numpy as np

SERIES, CHECKPOINT, SUMMARY, PROVENANCE = "series.csv", "checkpoint.npz", "summary.json", "provenance.json"
SERIES_COLUMNS = ("strain", "capsule", "species", "x", "y", "z", "D")

#: the words of bie's failure line for an inverted (folded) element (bie.solver), by which a
#: run's summary tells a fold from other failures (run_status, the workflow's on_fold)
FOLD_FAILURE = "inverted (folded) elements"

# bie's failure line for a fold: "step S (t = T, dt = ...): capsule I has inverted (folded)
# elements ...", with "; capsule I was G from capsule J: a fold in contact" where it was in
# contact (bie.solver.Solver._fail, bie.scenes.suspension.contact_advice)
_FOLD_LINE = re.compile(r"\(t = (?P<t>[-+0-9.eE]+), dt = [^)]*\): capsule (?P<i>\d+) has "
                        + re.escape(FOLD_FAILURE))
_CONTACT = re.compile(r"capsule (?P<i>\d+) was (?P<gap>[-+0-9.eE]+) from capsule (?P<j>\d+): a fold in contact")


def read_summary(run) -> dict | None:
    """The run's ``summary.json``, or None while its first session runs."""
    p = Path(run) / SUMMARY
    return json.loads(p.read_text()) if p.exists() else None


def run_status(run) -> str | None:
    """How a run ended, from its summary: "finished", "stopped" (SIGTERM or Ctrl-C, to be
    resumed), "failed: fold" (a folded element, :data:`FOLD_FAILURE`) or "failed" (another
    blow-up or error); None while it runs (no summary)."""
    s = read_summary(run)
    if s is None:
        return None
    if s.get("status") == "failed" and FOLD_FAILURE in (s.get("failure") or ""):
        return "failed: fold"
    return s.get("status")


def fold_event(summary: dict) -> dict | None:
    """Where a run folded, from its summary's failure line: ``strain``, ``capsule`` and, where it
    was in contact, the ``neighbour`` and their ``gap`` (else None); None where the run did not
    fail on a fold."""
    summary = summary or {}
    m = _FOLD_LINE.search(summary.get("failure") or "")
    if summary.get("status") != "failed" or m is None:
        return None
    c = _CONTACT.search(summary["failure"])
    contact = c is not None and int(c["i"]) == int(m["i"])
    return {"strain": float(m["t"]), "capsule": int(m["i"]),
            "neighbour": int(c["j"]) if contact else None, "gap": float(c["gap"]) if contact else None}


def run_record(run) -> tuple[str | None, dict]:
    """What a run folder says about how it was made: ``provenance.json`` (a copied run), else
    ``summary.json`` (a run in place, ended), else the configuration and sessions in
    ``checkpoint.npz`` (a run still going); (None, {}) if none."""
    from .files import checkpoint_meta

    for name in (PROVENANCE, SUMMARY):
        p = Path(run) / name
        if p.exists():
            return name, json.loads(p.read_text())
    p = Path(run) / CHECKPOINT
    if p.exists():
        meta = checkpoint_meta(p)
        return CHECKPOINT, {"config": meta["config"], "sessions": meta.get("history", [])}
    return None, {}


def read_series(path):
    """(strain (T,), y (T, N), species (N,)) from a ``series.csv`` (:func:`read_records`)."""
    rec = read_records(path)
    return rec[:, 0, 0], rec[:, :, 4], rec[0, :, 2].astype(int)


def read_records(path) -> np.ndarray:
    """The records of a ``series.csv`` as one array (T, N, columns), its last axis
    :data:`SERIES_COLUMNS`; refused (ValueError naming the file) where its columns are not
    those, it has no record, or a record does not list capsules 0..N-1 once each."""
    with open(path) as fh:
        r = csv.reader(fh)
        header = tuple(next(r))
        if header != SERIES_COLUMNS:
            raise ValueError(f"{path}: columns {header}, expected {SERIES_COLUMNS}")
        a = np.array([[float(v) for v in row] for row in r])
    if a.size == 0:
        raise ValueError(f"{path}: no records")
    n = int(a[:, 1].max()) + 1
    if a.shape[0] % n or np.any(a[:, 1].reshape(-1, n) != np.arange(n)):
        raise ValueError(f"{path}: records do not list capsules 0..{n - 1} once each")
    return a.reshape(-1, n, a.shape[1])


def series_up_to(series, t: float) -> str:
    """The text of ``series`` up to strain ``t``: the rows a run resumed from its checkpoint at
    ``t`` keeps.

    The rows recorded after the checkpoint are dropped (the run repeats them), and so is a last
    row a kill cut short (no newline, or fewer fields): all of its strain is after the
    checkpoint, since every row up to it was flushed before the checkpoint was written.
    """
    series = Path(series)
    if not series.exists():
        raise ValueError(f"--resume: {series} is missing: the rows recorded before the checkpoint are "
                         f"lost; restore it from a copy, or start the run afresh")
    lines = series.read_text().split("\n")
    header, body = lines[0], lines[1:-1]   # the part after the last newline is an unfinished row
    if tuple(header.split(",")) != SERIES_COLUMNS:
        raise ValueError(f"--resume: {series} does not start with the header {','.join(SERIES_COLUMNS)}")
    keep = [header] + [r for r in body
                       if r.count(",") == len(SERIES_COLUMNS) - 1 and float(r.split(",")[0]) <= t + 1e-9]
    return "\n".join(keep) + "\n"
