"""Helpers shared by the benchmark scripts: Richardson extrapolation and CSV output."""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np


def richardson(values):
    """Extrapolate the last three values of a sequence whose step halves each time.

    Returns (extrapolated value, observed order p, error estimate |extrapolated − finest|);
    outside the asymptotic range (differences not shrinking monotonically) the finest value,
    NaN and the last difference.
    """
    a, b, c = values[-3:]
    r = (a - b) / (b - c) if b != c else np.inf
    if not np.isfinite(r) or r <= 1.0:
        return c, float("nan"), abs(c - b)
    p = np.log2(r)
    ext = c + (c - b) / (2.0 ** p - 1.0)
    return ext, p, abs(ext - c)


def write_csv(path, rows) -> None:
    """Write a list of dicts as CSV (columns from the first row), creating the folder."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print(f"wrote {path}")
