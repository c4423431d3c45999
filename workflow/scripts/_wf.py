"""Glue shared by the workflow scripts: logging, thread limits, atomic writes.

No physics here: the scripts call the bie / hmc APIs and matplotlib only.
"""
from __future__ import annotations

import csv
import json
import math
import os
import sys
import time
from pathlib import Path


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


def _tmp(path):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return path, path.with_name(path.name + ".tmp")


def write_json(path, data) -> None:
    path, tmp = _tmp(path)
    tmp.write_text(json.dumps(data, indent=1, allow_nan=False))
    os.replace(tmp, path)


def read_json(path):
    with open(path) as fh:
        return json.load(fh)


def write_rows(path, header, rows) -> None:
    """Long-format CSV, written atomically; refuses non-finite numbers and rows of the wrong length."""
    path, tmp = _tmp(path)
    with open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for r in rows:
            if len(r) != len(header):
                raise ValueError(f"{path}: row {r} has {len(r)} fields, header {len(header)}")
            for v in r:
                if isinstance(v, float) and not math.isfinite(v):
                    raise ValueError(f"{path}: non-finite value in row {r}")
            w.writerow([f"{v:.10g}" if isinstance(v, float) else v for v in r])
    os.replace(tmp, path)


def atomic_savefig(fig, path, **kw) -> None:
    path, tmp = _tmp(path)
    fig.savefig(tmp, format=Path(path).suffix.lstrip("."), **kw)
    os.replace(tmp, path)
