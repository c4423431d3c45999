"""``python -m benchmarks suspension fold-remedies``: its variants, and a continuation that retakes
the run's own steps (the base variant is the run itself)."""
import csv
import dataclasses
import json
import shutil

import numpy as np
import pytest

from bie.scenes.driver import Output, run
from bie.scenes.suspension import SuspensionConfig
from tests._bench import run_benchmark

CONFIG = SuspensionConfig(ca=(0.2, 0.5), xf=0.0, phi=0.05, n=2, nsub=1, seed=1, record=0.5, strain=0.5)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Run ``a`` to strain 0.5 and its copy ``b``; then ``a`` continued to 1.0 (its steps)."""
    tmp = tmp_path_factory.mktemp("fold")
    run(CONFIG, Output(folder=tmp / "a"))
    shutil.copytree(tmp / "a", tmp / "b")
    steps_half = json.loads((tmp / "a" / "summary.json").read_text())["steps"]
    done = run(dataclasses.replace(CONFIG, strain=1.0), Output(folder=tmp / "a", resume=True))
    return tmp, done["steps"] - steps_half


def test_each_variant_changes_one_setting(runs):
    tmp, _ = runs
    names = ["base", "dt0.5", "range0.35", "strength4", "bending1e-3", "near", "nofold", "rkc4", "every"]
    r = run_benchmark("suspension", "fold-remedies", tmp / "b", "--to", "1.0", "--dry-run",
                      "--variants", *names, cwd=tmp)
    v = {x["variant"]: {k: y for k, y in x.items() if k != "variant"}
         for x in map(json.loads, r.stdout.splitlines()) if x}
    base = v["base"]
    assert base["quadrature"] is None and base["fold_check"] is True and base["bending"] == 0.0
    rep = base["repulsion"]
    for name, key, value in (("dt0.5", "dt_factor", 0.5), ("range0.35", "repulsion", [0.35, rep[1]]),
                             ("strength4", "repulsion", [rep[0], 4.0]), ("bending1e-3", "bending", 1e-3),
                             ("near", "quadrature", {"order": 4, "near": 3.0, "max_level": 6}),
                             ("nofold", "fold_check", False), ("rkc4", "scheme", "rkc4")):
        assert v[name][key] == value and {k: x for k, x in v[name].items() if k != key} == \
            {k: x for k, x in base.items() if k != key}, name
    assert base["scheme"] == "rk2" and base["multirate"] == "off" and v["every"] == base


def test_the_base_variant_keeps_the_runs_scheme_and_multirate(tmp_path):
    """A run of rkc4 with the slit's field held for the other capsules: the base variant retakes
    its steps; rk2 in its place takes others."""
    cfg = dataclasses.replace(CONFIG, scheme="rkc4", multirate="others")
    run(cfg, Output(folder=tmp_path / "a"))
    shutil.copytree(tmp_path / "a", tmp_path / "b")
    half = json.loads((tmp_path / "a" / "summary.json").read_text())["steps"]
    steps = run(dataclasses.replace(cfg, strain=1.0), Output(folder=tmp_path / "a", resume=True))["steps"] - half
    out = tmp_path / "fr.csv"
    run_benchmark("suspension", "fold-remedies", tmp_path / "b", "--to", "1.0", "--variants", "base", "rk2",
                  "every", "--out", out, cwd=tmp_path)
    rows = {x["variant"]: x for x in csv.DictReader(open(out))}
    assert (rows["base"]["scheme"], rows["base"]["multirate"]) == ("rkc4", "others")
    assert int(rows["base"]["steps"]) == steps != int(rows["rk2"]["steps"])
    assert (rows["every"]["scheme"], rows["every"]["multirate"]) == ("rkc4", "off")


@pytest.mark.parametrize("bad", ["dt", "near2", "stiff", "base1"])
def test_an_unknown_variant_is_refused(runs, bad):
    tmp, _ = runs
    r = run_benchmark("suspension", "fold-remedies", tmp / "b", "--to", "1.0", "--dry-run",
                      "--variants", bad, cwd=tmp, expect=1)
    assert "unknown variant" in r.stderr


def test_the_base_variant_retakes_the_runs_steps(runs):
    tmp, steps = runs
    out = tmp / "fr.csv"
    run_benchmark("suspension", "fold-remedies", tmp / "b", "--to", "1.0", "--variants", "base",
                  "dt0.25", "--trace", "0", "--out", out, cwd=tmp)
    rows = {x["variant"]: x for x in csv.DictReader(open(out))}
    assert float(rows["base"]["reached"]) == pytest.approx(1.0) and rows["base"]["folded"] == ""
    assert int(rows["base"]["steps"]) == steps
    assert int(rows["dt0.25"]["steps"]) > int(rows["base"]["steps"])
    assert 0 < float(rows["base"]["closest"]) < np.inf
    trace = list(csv.DictReader(open(tmp / "fr_trace.csv")))
    assert [(x["variant"], float(x["strain"])) for x in trace] == [("base", 1.0), ("dt0.25", 1.0)]
    assert 0 < float(trace[0]["sharpest_fold_deg"]) < 90 and float(trace[0]["nearest_other"]) > 0
