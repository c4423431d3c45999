"""How the tests run a benchmark: ``python -m benchmarks ...`` in a subprocess, never an import."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run_benchmark(*args, cwd, expect=0, threads=1, machine_speed=False, timeout=600):
    """Run ``python -m benchmarks ARGS`` in ``cwd`` (the repository on PYTHONPATH, numba on
    ``threads`` threads); assert its exit code is ``expect`` (None: any) and return the
    CompletedProcess.  ``machine_speed``: time the fixed kernel (off by default: seconds that
    most tests do not need)."""
    env = {**os.environ, "NUMBA_NUM_THREADS": str(threads),
           "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
    cmd = [sys.executable, "-m", "benchmarks", *([] if machine_speed else ["--no-machine-speed"]),
           *map(str, args)]
    r = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    if expect is not None:
        assert r.returncode == expect, f"{' '.join(cmd)}: exit {r.returncode}\n{r.stderr[-3000:]}"
    return r


def sidecar(path) -> dict:
    """The provenance sidecar of a benchmark output (``FILE`` → ``FILE.json``)."""
    return json.loads(Path(f"{path}.json").read_text())
