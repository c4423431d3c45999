"""Glue shared by the workflow scripts: logging, thread limits, the figure CSV header, file I/O.

No physics here: the scripts call the bie / hmc APIs and matplotlib only.  Files are
written by margio.files (atomic: a temporary file renamed over the target, the project's
one CSV number format), the writer the bie and hmc CLIs use.
"""
from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

from margio.files import atomic_path, write_csv, write_json  # noqa: F401 (write_json: for the scripts)

#: columns of every figure CSV (long format: one plotted number per row; check_outputs.py reads them)
FIG_HEADER = ["panel", "quantity", "method", "system", "case", "species", "xf", "x_name", "x", "value", "err",
              "reliable", "burn_in_fraction"]


def limit_threads(n: int) -> None:
    """Cap BLAS/OpenMP/numba threads at the job's ``threads:`` (call before importing numpy)."""
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
        os.environ[var] = str(int(n))


class Log:
    """Progress lines with elapsed time into the job's log file (and nothing on stdout)."""

    def __init__(self, path, name):
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        self.fh = open(path, "w", buffering=1)
        self.name = name
        self.t0 = time.perf_counter()

    def __call__(self, msg, done=None, total=None):
        el = time.perf_counter() - self.t0
        eta = ""
        if done is not None and total:
            rem = el * (total - done) / max(done, 1e-12)
            eta = f" remaining ~{rem:.0f}s"
        self.fh.write(f"[{time.strftime('%H:%M:%S')}] {self.name}: {msg} elapsed {el:.1f}s{eta}\n")

    def redirect_stderr(self):
        """Warnings and tracebacks of the job (Python's and C libraries' stderr) go to the log."""
        sys.stderr.flush()
        os.dup2(self.fh.fileno(), 2)
        sys.stderr = self.fh
        return self


def read_json(path):
    with open(path) as fh:
        return json.load(fh)


def write_rows(path, header, rows) -> None:
    """Long-format CSV, atomically, in the project's one CSV format (margio.files.write_csv:
    header row, floats as CSV_FORMAT, non-finite numbers and rows of the wrong length refused)."""
    write_csv(path, header, rows)


def atomic_savefig(fig, path, **kw) -> None:
    """A matplotlib figure written atomically (margio.files.atomic_path; format from the suffix)."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=Path(path).suffix.lstrip("."), **kw)
