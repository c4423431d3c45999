"""benchmarks/bie_scenes.py rigid-summary: the nearly rigid pair's mesh convergence per Ca."""
import csv
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))
import bie_scenes as BS  # noqa: E402

COLUMNS = ["ca", "delta", "nsub", "bending", "order", "near", "max_level", "dt_factor", "Delta",
           "min_gap", "failure"]


def _rows(path, rows):
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        w.writeheader()
        for r in rows:
            w.writerow({"delta": 1.0, "bending": 1e-4, "order": 2, "near": 2.0, "max_level": 4,
                        "dt_factor": 0.5, "failure": "", **r})


def _level(ca, nsub, limit, c, p=2.0, gap=0.1, **kw):
    h = 2.0 ** (2 - nsub)                    # the edge, relative to nsub 2
    return {"ca": ca, "nsub": nsub, "Delta": limit - c * h ** p, "min_gap": gap - 0.01 * h ** p, **kw}


def test_order_limit_and_power_law_are_recovered(tmp_path, monkeypatch):
    monkeypatch.setattr(BS, "OUT", tmp_path)
    src = tmp_path / "rows.csv"
    # Δ∞ ∝ Ca^0.25; Ca 0.02 converges at order 2, Ca 0.01 at order 1.5; Ca 0.005 lacks nsub 4
    rows = [_level(0.02, n, 0.2, 0.02) for n in (2, 3, 4)]
    rows += [_level(0.01, n, 0.2 * 0.5 ** 0.25, 0.03, p=1.5) for n in (2, 3, 4)]
    rows += [_level(0.005, n, 0.15, 0.04) for n in (2, 3)]
    rows += [_level(0.02, 4, 0.5, 0.1, bending=0.0),                # another E_b: left out
             _level(0.02, 3, 0.5, 0.1, failure="overlap", Delta="")]   # a failed pass: left out
    _rows(src, rows)
    out = BS.rigid_summary(src)
    by = {r["ca"]: r for r in out}
    assert by[0.02]["order"] == pytest.approx(2.0) and by[0.02]["Delta_limit"] == pytest.approx(0.2)
    assert by[0.01]["order"] == pytest.approx(1.5)
    assert by[0.01]["Delta_limit"] == pytest.approx(0.2 * 0.5 ** 0.25)
    assert by[0.02]["gap_limit"] == pytest.approx(0.1)
    assert by[0.005]["levels"] == "2 3" and np.isnan(by[0.005]["Delta_limit"])
    assert (tmp_path / "rigid_pair_summary.csv").is_file()
    assert (tmp_path / "rigid_pair_convergence.png").stat().st_size > 10_000


def test_two_rows_of_one_level_are_refused(tmp_path, monkeypatch):
    monkeypatch.setattr(BS, "OUT", tmp_path)
    src = tmp_path / "rows.csv"
    _rows(src, [_level(0.02, 2, 0.2, 0.02), _level(0.02, 2, 0.21, 0.02)])
    with pytest.raises(ValueError, match="two rows for Ca 0.02 at nsub 2"):
        BS.rigid_summary(src, figure=False)


def test_the_stored_rows_converge_at_every_ca(tmp_path, monkeypatch):
    """The committed rows (data/benchmarks/rigid_pair.csv): every Ca converges from below to a
    displacement that is not the rigid-sphere 0 — Ca 0.02 and 0.01 at second order, Ca 0.005
    (whose nsub-2 level lags the most) at an observed order above 1 — and the limit falls with
    Ca as a small power."""
    monkeypatch.setattr(BS, "OUT", tmp_path)
    out = {r["ca"]: r for r in BS.rigid_summary(ROOT / "data/benchmarks/rigid_pair.csv", figure=False)}
    for ca in (0.02, 0.01):
        assert 1.8 <= out[ca]["order"] <= 2.3 and out[ca]["Delta_limit"] > 0.15
    r = out[0.005]
    d = [r[f"Delta_n{n}"] for n in (2, 3, 4)]
    assert d[0] < d[1] < d[2] and d[2] - d[1] < 0.5 * (d[1] - d[0])    # observed order > 1
    assert r["order"] > 1.0
    assert r["Delta_limit"] > 0.1 and r["Delta_limit"] - r["Delta_n4"] < 0.05 * r["Delta_limit"]
    g = [r[f"gap_n{n}"] for n in (2, 3, 4)]             # the film opens, converging
    assert g[0] < g[1] < g[2] and g[2] - g[1] < 0.5 * (g[1] - g[0])
    ca = np.array([0.02, 0.01, 0.005])
    lim = [out[c]["Delta_limit"] for c in ca]
    assert lim[0] > lim[1] > lim[2]                     # falls with Ca ...
    q = np.polyfit(np.log(ca), np.log(lim), 1)[0]
    assert 0.0 < q < 0.5, q                             # ... as a small power
