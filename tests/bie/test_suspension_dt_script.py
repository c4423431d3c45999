"""``python -m benchmarks suspension dt`` and ``suspension speed``: scheme variants on a resumed run."""
import csv

import pytest

from bie.scenes import driver as D
from bie.scenes import suspension as S
from tests._bench import run_benchmark


@pytest.mark.parametrize("bad,why", [("rk9:1", "unknown scheme 'rk9'"), ("rk2:x", "must be a number"),
                                     ("rk2:0", "must be > 0"), ("rk2", "must be a number")])
def test_a_variant_that_is_not_scheme_factor_is_refused(tmp_path, bad, why):
    r = run_benchmark("suspension", "dt", "RUN", "--variants", "rkc4:0.75", bad, cwd=tmp_path,
                      expect=2)
    assert why in r.stderr


def test_suspension_dt_compares_schemes_from_one_checkpoint(tmp_path):
    run = tmp_path / "run"
    config = S.SuspensionConfig(ca=(0.2, 0.5), xf=0.5, phi=0.05, n=2, strain=0.1, nsub=1, seed=1,
                                record=0.05, checkpoint_every=0.1)
    D.run(config, D.Output(folder=run))
    out = tmp_path / "dt.csv"
    run_benchmark("suspension", "dt", run, "--variants", "rk2:0.5", "rkc3:0.5", "rk2:0.5",
                  "--strain", "0.5", "--out", out, cwd=tmp_path)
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
    r = run_benchmark("suspension", "speed", "--variants", "rkc3:0.5", cwd=tmp_path, expect=2,
                      timeout=120)
    assert "--variants needs --from" in r.stderr
