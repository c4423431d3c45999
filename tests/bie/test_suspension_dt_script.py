"""benchmarks/suspension_dt.py and suspension_speed.py: scheme variants on a resumed run."""
import argparse
import csv
import os
import subprocess
import sys
from pathlib import Path

import pytest

from bie.scenes import driver as D
from bie.scenes import suspension as S

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))
from _common import scheme_factor  # noqa: E402


def test_scheme_factor_parses_and_refuses():
    assert scheme_factor("rkc4:0.75") == ("rkc4", 0.75)
    for bad, why in (("rk9:1", "unknown scheme 'rk9'"), ("rk2:x", "must be a number"),
                     ("rk2:0", "must be > 0"), ("rk2", "must be a number")):
        with pytest.raises(argparse.ArgumentTypeError, match=why):
            scheme_factor(bad)


def _run(script, *args, tmp):
    env = {**os.environ, "NUMBA_NUM_THREADS": "1"}
    r = subprocess.run([sys.executable, str(ROOT / "benchmarks" / script), *args],
                       cwd=tmp, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    return r


def test_suspension_dt_compares_schemes_from_one_checkpoint(tmp_path):
    run = tmp_path / "run"
    config = S.SuspensionConfig(ca=(0.2, 0.5), xf=0.5, phi=0.05, n=2, strain=0.1, nsub=1, seed=1,
                                record=0.05, checkpoint_every=0.1)
    D.run(config, D.Output(folder=run))
    out = tmp_path / "dt.csv"
    _run("suspension_dt.py", str(run), "--variants", "rk2:0.5", "rkc3:0.5", "rk2:0.5",
         "--strain", "0.5", "--out", str(out), tmp=tmp_path)
    rows = list(csv.DictReader(out.open()))
    assert [(r["scheme"], float(r["dt_factor"])) for r in rows] == [("rk2", 0.5), ("rkc3", 0.5),
                                                                   ("rk2", 0.5)]
    assert int(rows[1]["evaluations"]) == 3 * int(rows[1]["steps"])
    assert int(rows[0]["evaluations"]) == 2 * int(rows[0]["steps"])
    # the longer rkc3 step: fewer steps; the repeat of the first run: identical trajectories
    assert int(rows[1]["steps"]) < int(rows[0]["steps"])
    assert float(rows[2]["max_dx_vs_first"]) == 0.0
    assert 0.0 < float(rows[1]["max_dx_vs_first"]) < 1e-2


def test_suspension_speed_refuses_variants_without_a_run(tmp_path):
    env = {**os.environ, "NUMBA_NUM_THREADS": "1"}
    r = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "suspension_speed.py"),
                        "--variants", "rkc3:0.5"], cwd=tmp_path, env=env, capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 2 and "--variants needs --from" in r.stderr
