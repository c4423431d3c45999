"""benchmarks/fold_remedies.py: its variants, its fold angle, and a continuation that retakes the
run's own steps (the base variant is the run itself)."""
import csv
import dataclasses
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bie import mesh as M
from bie.scenes import suspension as S
from bie.scenes.driver import Output, run

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))
import fold_remedies as FR  # noqa: E402

CFG = {"repulsion": [0.25, 1.0], "bending": 0.0}


def test_each_variant_changes_one_setting():
    base = FR.parse_variant("base", CFG)
    assert base == {"dt_factor": 1.0, "quadrature": None, "repulsion": [0.25, 1.0], "bending": 0.0,
                    "fold_check": True}
    for name, key, value in (("dt0.5", "dt_factor", 0.5), ("range0.35", "repulsion", [0.35, 1.0]),
                             ("strength4", "repulsion", [0.25, 4.0]), ("bending1e-3", "bending", 1e-3),
                             ("near", "quadrature", FR.FINE_NEAR), ("nofold", "fold_check", False)):
        v = FR.parse_variant(name, CFG)
        assert v[key] == value and {k: x for k, x in v.items() if k != key} == \
            {k: x for k, x in base.items() if k != key}
    for bad in ("dt", "near2", "stiff", "base1"):
        with pytest.raises(SystemExit, match="unknown variant"):
            FR.parse_variant(bad, CFG)


def test_sharpest_fold_angle_is_small_on_a_sphere_and_past_90_on_a_fold():
    m = M.icosphere(2)
    assert FR.fold_measures(m.x, m.faces)["sharpest_fold_deg"] < 20.0
    x = m.x.copy()
    a, b = m.faces[0, :2]
    x[[a, b]] = x[[b, a]]                     # the solver's fold check trips here
    assert M.measures(x, m.faces).min_fold <= 0
    assert FR.fold_measures(x, m.faces)["sharpest_fold_deg"] > 90.0


def test_the_base_variant_retakes_the_runs_steps(tmp_path):
    config = S.SuspensionConfig(ca=(0.2, 0.5), xf=0.0, phi=0.05, n=2, nsub=1, seed=1, record=0.5,
                                strain=0.5)
    run(config, Output(folder=tmp_path / "a"))
    shutil.copytree(tmp_path / "a", tmp_path / "b")
    steps_half = json.loads((tmp_path / "a" / "summary.json").read_text())["steps"]
    done = run(dataclasses.replace(config, strain=1.0), Output(folder=tmp_path / "a", resume=True))
    out = tmp_path / "fr.csv"
    r = subprocess.run([sys.executable, str(ROOT / "benchmarks/fold_remedies.py"), str(tmp_path / "b"),
                        "--to", "1.0", "--variants", "base", "dt0.25", "--trace", "0", "--out", str(out)],
                       capture_output=True, text=True, cwd=ROOT, env={**os.environ, "NUMBA_NUM_THREADS": "1"})
    assert r.returncode == 0, r.stderr
    rows = {x["variant"]: x for x in csv.DictReader(open(out))}
    assert float(rows["base"]["reached"]) == pytest.approx(1.0) and rows["base"]["folded"] == ""
    assert int(rows["base"]["steps"]) == done["steps"] - steps_half
    assert int(rows["dt0.25"]["steps"]) > int(rows["base"]["steps"])
    assert 0 < float(rows["base"]["closest"]) < np.inf
    trace = list(csv.DictReader(open(tmp_path / "fr_trace.csv")))
    assert [(x["variant"], float(x["strain"])) for x in trace] == [("base", 1.0), ("dt0.25", 1.0)]
    assert 0 < float(trace[0]["sharpest_fold_deg"]) < 90 and float(trace[0]["nearest_other"]) > 0
